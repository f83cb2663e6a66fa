"""Reinforcement-learning environments on the auv-mj model: dm_control (``auv_mj.envs.dmc``)."""
