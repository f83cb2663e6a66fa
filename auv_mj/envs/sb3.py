"""Stable-Baselines3 adapter for the compiled vector environment (needs the ``rl`` extra).

Stable-Baselines3 trains on its own ``VecEnv`` interface, not on Gymnasium's ``VectorEnv``; wrapping
N single environments in its ``DummyVecEnv`` would step them one by one in Python.
`VecEnvAdapter` exposes a `PathFollowingVectorEnv` (same-step autoreset) as an SB3 ``VecEnv``, so
``PPO("MlpPolicy", VecEnvAdapter(PathFollowingVectorEnv(16, ...)))`` trains on vehicles stepped in
compiled code. Observations are handed over as float32 (SB3's policies compute in float32).
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from auv_mj.envs.vector import PathFollowingVectorEnv

__all__ = ["VecEnvAdapter", "make_vec_env"]


class VecEnvAdapter(VecEnv):
    """A same-step-autoreset `PathFollowingVectorEnv` as a Stable-Baselines3 ``VecEnv``."""

    def __init__(self, venv: PathFollowingVectorEnv):
        if venv.metadata["autoreset_mode"] != AutoresetMode.SAME_STEP:
            raise ValueError("VecEnvAdapter needs a vector environment with autoreset_mode=SAME_STEP")
        self.venv = venv
        single = venv.single_observation_space
        obs_space = spaces.Box(single.low.astype(np.float32), single.high.astype(np.float32), dtype=np.float32)  # pyright: ignore[reportAttributeAccessIssue]
        super().__init__(venv.num_envs, obs_space, venv.single_action_space)
        self._actions = None

    def reset(self):
        seed = self._seeds[0]
        obs, _ = self.venv.reset(seed=seed)
        self._reset_seeds()
        return obs.astype(np.float32)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        infos = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i] = {"terminal_observation": info["final_obs"][i].astype(np.float32),
                        "TimeLimit.truncated": bool(truncated[i])}
        return obs.astype(np.float32), reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        raise AttributeError("the sub-environments of a compiled vector environment have no attributes to set")

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        raise AttributeError(f"the sub-environments of a compiled vector environment have no method {method_name!r}")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]


def make_vec_env(num_envs: int, **kwargs) -> VecEnvAdapter:
    """`VecEnvAdapter` over a new same-step `PathFollowingVectorEnv` (kwargs as for that class)."""
    return VecEnvAdapter(PathFollowingVectorEnv(num_envs, autoreset_mode=AutoresetMode.SAME_STEP, **kwargs))
