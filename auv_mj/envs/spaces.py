"""What both Gymnasium environments (`gymnasium_env`, `vector`) share about their spaces and episodes.

Kept apart from `gymnasium_env` because that module needs dm-control (its plant is the dm_control
domain), while the vector env runs without it (Python >= 3.13, where dm-control does not install).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from auv_mj.envs.task import FAILED, FINISHED, RUNNING

__all__ = ["DTYPE", "STATUS_NAMES", "episode_spec"]

DTYPE = np.float32   #: dtype of the observation and action spaces (and of the observations)
STATUS_NAMES = {RUNNING: "running", FAILED: "failed", FINISHED: "finished"}


def episode_spec(spec, max_steps: int):
    """`spec` (set by ``gymnasium.make``) with ``max_episode_steps`` = the environment's own limit."""
    if spec is None or spec.max_episode_steps is not None:
        return spec
    return dataclasses.replace(spec, max_episode_steps=int(max_steps))
