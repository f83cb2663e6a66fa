"""Reinforcement-learning environments on the auv-mj model.

- ``auv_mj.envs.task``: the task (observation, reward, episode end), defined once, compiled;
- ``auv_mj.envs.dmc``: dm_control environment on the MuJoCo plant (``dmc.load``);
- ``auv_mj.envs.gymnasium_env``: the Gymnasium environment ``auv_mj/PathFollowing-v0``;
- ``auv_mj.envs.vector``: a Gymnasium ``VectorEnv`` stepping N analytic-plant vehicles in compiled code;
- ``auv_mj.envs.randomization``: per-episode domain randomisation.
"""

#: why the dm_control environment is unavailable where dm-control is not installed (one line)
DM_CONTROL_MISSING = ("the dm_control environment (auv_mj.envs.dmc) needs dm-control, which is not installed: "
                      "pip install dm-control==1.0.52 (its dependency labmaze publishes wheels for Python 3.11 "
                      "and 3.12 only; on other versions it builds from source and needs bazel)")


def require_dm_control() -> None:
    """Raise ModuleNotFoundError with :data:`DM_CONTROL_MISSING` if dm_control cannot be imported."""
    try:
        import dm_control  # noqa: F401
    except ModuleNotFoundError as exc:
        if (exc.name or "").split(".")[0] not in ("dm_control", "labmaze"):
            raise
        raise ModuleNotFoundError(DM_CONTROL_MISSING, name="dm_control") from None
