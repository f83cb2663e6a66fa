"""Reinforcement-learning environments on the auv-mj model.

- ``auv_mj.envs.task``: the task (observation, reward, episode end), defined once, compiled;
- ``auv_mj.envs.dmc``: dm_control environment on the MuJoCo plant (``dmc.load``);
- ``auv_mj.envs.gymnasium_env``: the Gymnasium environment ``auv_mj/PathFollowing-v0``;
- ``auv_mj.envs.vector``: a Gymnasium ``VectorEnv`` stepping N analytic-plant vehicles in compiled code;
- ``auv_mj.envs.randomization``: per-episode domain randomisation.
"""
