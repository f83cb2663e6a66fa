"""The Gymnasium environment ``auv_mj/PathFollowing-v0``: the dm_control task behind Gymnasium's API.

``gymnasium.make("auv_mj/PathFollowing-v0", path="circle")`` (registered by ``import auv_mj``) gives
a `PathFollowingEnv`: the same MuJoCo plant, task and seeds as `auv_mj.envs.dmc.load`, with

- ``action_space`` = ``Box(-1, 1, (2,), float32)`` (port and starboard thrust, mapped to the limits);
- ``observation_space`` = ``Box(low, high, (9,), float32)`` (one dtype for both spaces, SB3's), the fields of
  `auv_mj.envs.task.OBSERVATION` (s1, y1, sin and cos of the heading error, u, v, r, curvature,
  speed error);
- ``terminated`` when the vehicle leaves the corridor (failure) or reaches the end of the path;
  ``truncated`` at the time limit;
- ``info``: ``status`` ("running", "failed", "finished") and ``progress`` (furthest arc length [m]);
- ``render_mode="rgb_array"``: frames from the hull-tracking camera (needs an OpenGL backend through
  ``MUJOCO_GL``: ``egl`` on a GPU, ``osmesa`` in software; without one `render` raises one line
  saying so, `RENDER_BACKEND_HINT`);
- ``spec.max_episode_steps`` (made with ``gymnasium.make``): the time limit in control steps,
  ``time_limit / control_period``; the environment truncates there itself, so no TimeLimit wrapper
  is added and a ``time_limit`` passed to ``make`` is honoured.

``reset(seed=s)`` starts the same sequence of episodes as ``dmc.load(random=s)`` and as sub-environment
``i`` of ``PathFollowingVectorEnv`` reset with seed ``s - i``.
"""

from __future__ import annotations

import os

import gymnasium
import numpy as np
from gymnasium import spaces

from auv_mj.envs import dmc
from auv_mj.envs.randomization import Randomization
from auv_mj.envs.spaces import DTYPE, STATUS_NAMES, episode_spec
from auv_mj.envs.task import RUNNING, TaskConfig

__all__ = ["PathFollowingEnv", "ENV_ID", "STATUS_NAMES", "RENDER_BACKEND_HINT", "DTYPE", "episode_spec"]

RENDER_BACKEND_HINT = ("rendering needs an OpenGL backend: set MUJOCO_GL=egl (GPU, headless) or MUJOCO_GL=osmesa "
                       "(software) in the environment before the first import of auv_mj or dm_control")



ENV_ID = "auv_mj/PathFollowing-v0"


class PathFollowingEnv(gymnasium.Env):
    """Path following with the flat-fish AUV on the MuJoCo plant (module docstring).

    Parameters
    ----------
    path : str or Path
        Built-in path name or path object (default "paper-ellipse").
    vehicle : str
    time_limit : float
        Truncation [s].
    randomization : Randomization, optional
        Per-episode vehicle and current (default ±20 % coefficients).
    config : TaskConfig, optional
    render_mode : {None, "rgb_array"}
    width, height : int
        Frame size [px].
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, path="paper-ellipse", vehicle: str = "flatfish-185", time_limit: float = 120.0,
                 randomization: Randomization | None = None, config: TaskConfig | None = None,
                 render_mode: str | None = None, width: int = 320, height: int = 240):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array' (got {render_mode!r})")
        self.render_mode, self.width, self.height = render_mode, int(width), int(height)
        self.dm_env = dmc.load(path, vehicle, time_limit=time_limit, randomization=randomization, config=config)
        self.task = self.dm_env.task
        pt = self.task.task
        self.metadata = {**self.metadata, "render_fps": round(1.0 / pt.config.control_period)}
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=DTYPE)
        self.observation_space = spaces.Box(pt.low.astype(DTYPE), pt.high.astype(DTYPE), dtype=DTYPE)
        self.max_episode_steps = int(round(time_limit / pt.config.control_period))

    @property
    def spec(self):   # gymnasium.make sets it; it then carries the environment's own episode limit
        return self.__dict__.get("_spec")

    @spec.setter
    def spec(self, value) -> None:
        self.__dict__["_spec"] = episode_spec(value, self.max_episode_steps)

    def _obs(self) -> np.ndarray:
        return self.task._obs[0].astype(DTYPE)

    def _info(self) -> dict:
        return {"status": STATUS_NAMES[self.task.status], "progress": self.task.progress}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.task._random = np.random.RandomState(seed)
        self.dm_env.reset()
        return self._obs(), self._info()

    def step(self, action):
        ts = self.dm_env.step(np.asarray(action, dtype=np.float64))
        terminated = self.task.status != RUNNING
        truncated = bool(ts.last() and not terminated)
        return self._obs(), float(ts.reward), terminated, truncated, self._info()

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        try:
            return self.dm_env.physics.render(height=self.height, width=self.width, camera_id=dmc.CAMERA)
        except Exception as exc:   # dm_control / PyOpenGL without a GL platform: say what to set
            text = f"{type(exc).__name__} {exc}".lower()
            if any(k in text for k in ("opengl", "egl", "osmesa", "glfw", "platform", "display", "gl context")):
                raise RuntimeError(f"{RENDER_BACKEND_HINT} (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}: "
                                   f"{' '.join(str(exc).split())[:160]})") from None
            raise

    def close(self):
        self.dm_env.close()
