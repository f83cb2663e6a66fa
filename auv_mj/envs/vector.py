"""A Gymnasium ``VectorEnv`` of N vehicles stepped together in compiled code.

``gymnasium.make_vec("auv_mj/PathFollowing-v0", num_envs=1000)`` (or `PathFollowingVectorEnv`
directly) steps N copies of the path-following task of `auv_mj.envs.task` on the **analytic plant**
(auv_mj.physics.dynamics): one call of the compiled `_vector_step` per ``step`` maps the N actions to
thrusts, integrates every vehicle over the control period with the plant's RK4 (`dynamics.rk4_step`, the
same integrator as `AnalyticPlant`), advances the guidance's virtual targets and computes
observations, rewards and episode ends with the task's kernels (`task_step`, shared with the dm_control
and Gymnasium environments). The vehicles are split into chunks of `CHUNK` that a pool of
threads steps in parallel (the compiled kernel releases the GIL; a chunk goes to whichever thread
is free, so a core taken by another process delays only its chunk, and idle threads block instead
of spinning); Python touches only the sub-environments that start a new episode.

``plant="mujoco"`` steps the same N vehicles on the **MuJoCo plant** instead (one
``mujoco.batch.Batch`` of N simulations, `auv_mj.physics.plants.MujocoPlant`, per-episode parameters
written into each simulation's model copy): the plant of the single environment, so a policy trained
on this vector environment is trained on the plant it is evaluated on (slower than the analytic one).

Spaces are the single environment's, batched: observations ``(N, 9)`` float32, actions ``(N, 2)``
float32 in [-1, 1]. Autoreset is Gymnasium's default ``NEXT_STEP`` mode: the step after an episode ended
resets that sub-environment (its action is ignored, reward 0, neither terminated nor truncated);
``autoreset_mode=AutoresetMode.SAME_STEP`` resets it in the step that ended the episode and returns
the last observation in ``info["final_obs"]`` (mask ``info["_final_obs"]``), as RL libraries such
as Stable-Baselines3 expect (`auv_mj.envs.sb3.VecEnvAdapter`).
``reset(seed=s)`` seeds sub-environment ``i`` with ``s + i``; its episodes are then those of the
single environment reset with seed ``s + i`` (same starts, vehicles and currents), on the analytic
instead of the MuJoCo plant.

``info`` holds, per sub-environment (Gymnasium's vector convention, each key with its ``_key`` mask):
``status`` ("running", "failed", "finished", as the single environment's) and ``progress`` (furthest
arc length [m]); `status` and `progress` are also attributes (status as `auv_mj.envs.task` codes).
``spec.max_episode_steps`` (made with ``gymnasium.make_vec``) is the time limit in control steps.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numba import njit

from auv_mj.envs.randomization import Randomization
from auv_mj.envs.spaces import DTYPE, STATUS_NAMES, episode_spec
from auv_mj.envs.task import (
    OBSERVATION,
    RUNNING,
    STATE,
    PathTask,
    TaskConfig,
    action_to_thrust,
    episode_generator,
    task_observe,
    task_step,
)
from auv_mj.guidance import paths
from auv_mj.physics import dynamics
from auv_mj.physics.vehicle import load_vehicle

__all__ = ["PathFollowingVectorEnv", "CHUNK", "PLANTS"]

CHUNK = 128   # vehicles per work item of the thread pool
PLANTS = ("analytic", "mujoco")
_NAMES = np.array([STATUS_NAMES[k] for k in sorted(STATUS_NAMES)], dtype=object)


class PathFollowingVectorEnv(VectorEnv):
    """N path-following vehicles on the analytic plant, stepped in compiled code (module docstring).

    Parameters
    ----------
    num_envs : int
    path, vehicle, time_limit, randomization, config
        As for `auv_mj.envs.gymnasium_env.PathFollowingEnv`.
    render_mode : None
        Rendering is the single (MuJoCo) environment's.
    autoreset_mode : AutoresetMode
        NEXT_STEP (default) or SAME_STEP (module docstring).
    threads : int, optional
        Threads stepping the vehicles (default: the CPU count; 1 for fewer than 2 `CHUNK` vehicles).
    plant : {"analytic", "mujoco"}
        The plant stepped (module docstring).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 16, path="paper-ellipse", vehicle: str = "flatfish-185",
                 time_limit: float = 120.0, randomization: Randomization | None = None,
                 config: TaskConfig | None = None, render_mode: str | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, threads: int | None = None,
                 plant: str = "analytic"):
        if plant not in PLANTS:
            raise ValueError(f"plant must be one of {PLANTS} (got {plant!r})")
        mode = AutoresetMode(autoreset_mode)
        if mode == AutoresetMode.DISABLED:
            raise ValueError("autoreset_mode must be NEXT_STEP or SAME_STEP")
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        if render_mode is not None:
            raise ValueError("the vector environment does not render (use the single environment)")
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1 (got {num_envs})")
        self.num_envs = n = int(num_envs)
        self.render_mode = None
        cfg = config if config is not None else TaskConfig()
        nominal = load_vehicle(vehicle)
        path_obj = paths.make_path(path) if isinstance(path, str) else path
        self.task = PathTask(path_obj, cfg, nominal, randomization or Randomization())
        self.max_steps = int(round(time_limit / cfg.control_period))
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=DTYPE)
        self.single_observation_space = spaces.Box(self.task.low.astype(DTYPE), self.task.high.astype(DTYPE),
                                                   dtype=DTYPE)
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)
        self._lag = nominal.thruster_tau > 0
        self._x = np.zeros((n, 8))          # (x, y, psi, u, v, r, T_port, T_stbd), dynamics.rk4_step's row
        self._prm = np.tile(dynamics.param_vector(nominal), (n, 1))
        self._current = np.zeros((n, 2))
        self._st = np.zeros((n, len(STATE)))
        self._gout = self.task.guidance_output(n)
        self._obs = np.zeros((n, len(OBSERVATION)))
        self._reward = np.zeros(n)
        self.status = np.zeros(n, dtype=np.int64)
        self._steps = np.zeros(n, dtype=np.int64)
        self._needs_reset = np.zeros(n, dtype=np.bool_)
        self._random = [np.random.RandomState() for _ in range(n)]
        self.threads = int(threads) if threads else (os.cpu_count() or 1)
        if n < 2 * CHUNK:
            self.threads = 1
        self._chunks = [(lo, min(lo + CHUNK, n)) for lo in range(0, n, CHUNK)]
        self._pool = ThreadPoolExecutor(self.threads, thread_name_prefix="auv_mj-vector") if self.threads > 1 else None
        self.plant = plant
        self._mj = None
        if plant == "mujoco":
            from auv_mj.physics import model as mjmodel
            from auv_mj.physics.plants import MujocoPlant

            self._mj = MujocoPlant(nominal, n=n, dt=cfg.dt)
            self._mj_fields = {name: self._mj.batch.expand(name)
                               for name in mjmodel.plant_fields(nominal, self._mj.model)}
            self._mj.set_current(np.zeros(2))

    @property
    def spec(self):   # gymnasium.make_vec sets it; it then carries the episode limit
        return self.__dict__.get("_spec")

    @spec.setter
    def spec(self, value) -> None:
        self.__dict__["_spec"] = episode_spec(value, self.max_steps)

    def _info(self) -> dict:
        every = np.ones(self.num_envs, dtype=np.bool_)
        return {"status": _NAMES[self.status], "_status": every, "progress": self.progress, "_progress": every}

    # -- episodes ---------------------------------------------------------------------------
    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"need {self.num_envs} seeds (got {len(seeds)})")
            self._random = [np.random.RandomState(s) for s in seeds]
            self._np_random, self._np_random_seed = np.random.default_rng(seeds[0]), seeds[0]
        self._start(np.arange(self.num_envs))
        return self._obs.astype(DTYPE), self._info()

    def _start(self, ids: np.ndarray) -> None:
        """New episodes for sub-environments `ids` (draws in Python, observation compiled)."""
        t = self.task
        for i in ids:
            state, params, current = t.draw_episode(episode_generator(self._random[i]))
            self._x[i] = 0.0                # thrusters at rest (a lag starts from zero thrust)
            self._x[i, :6] = state
            self._prm[i] = dynamics.param_vector(params)
            self._current[i] = current
            if self._mj is not None:
                self._mj_start(int(i), state, params)
        if self._mj is not None:
            self._mj.set_current(self._current)
        self._st[ids] = 0.0
        self._steps[ids] = 0
        self.status[ids] = RUNNING
        self._needs_reset[ids] = False
        _observe_many(np.asarray(ids, dtype=np.int64), self._x, self._st, *t.kernel_args, self._gout, self._obs)  # pyright: ignore[reportCallIssue]

    def step(self, actions):
        a = np.ascontiguousarray(actions, dtype=np.float64).reshape(self.num_envs, 2)
        t, cfg = self.task, self.task.config
        restart = self._needs_reset.copy()
        args = (~restart, self._x, a, self._prm, self._lag, self._current, self._st, *t.kernel_args, cfg.dt,
                cfg.substeps, cfg.control_period, self._gout, self._obs, self._reward, self.status)
        if self._mj is not None:
            self._mj_step(~restart, a)
        elif self._pool is None:
            _vector_step(0, self.num_envs, *args)  # pyright: ignore[reportCallIssue]
        else:
            for f in [self._pool.submit(_vector_step, lo, hi, *args) for lo, hi in self._chunks]:  # pyright: ignore[reportCallIssue]
                f.result()
        self._steps += 1
        terminated = self.status != RUNNING
        truncated = (self._steps >= self.max_steps) & ~terminated
        info = self._info()
        if restart.any():
            ids = np.flatnonzero(restart)
            self._start(ids)
            self._reward[ids] = 0.0
            terminated[ids] = False
            truncated[ids] = False
        ended = terminated | truncated
        if self.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP:
            if ended.any():
                final = np.empty(self.num_envs, dtype=object)
                ids = np.flatnonzero(ended)
                for i in ids:
                    final[i] = self._obs[i].copy()
                info = {**info, "final_obs": final, "_final_obs": ended.copy()}
                self._start(ids)
        else:
            self._needs_reset = ended
        return self._obs.astype(DTYPE), self._reward.copy(), terminated, truncated, info

    # -- the MuJoCo plant ---------------------------------------------------------------------
    def _mj_start(self, i: int, state: np.ndarray, params) -> None:
        """Simulation i of the batch: this episode's parameters in its model copy, the start state."""
        from auv_mj.physics import model as mjmodel

        mj = self._mj
        assert mj is not None
        mjmodel.write_plant_fields(self._mj_fields, i, params, mj.model)
        c, sn = np.cos(state[2]), np.sin(state[2])
        mj._qpos[i] = state[0:3]
        mj._qvel[i] = (c * state[3] - sn * state[4], sn * state[3] + c * state[4], state[5])
        mj._ctrl[i] = 0.0
        if mj._act is not None:
            mj._act[i] = 0.0

    def _mj_step(self, active: np.ndarray, actions: np.ndarray) -> None:
        """One control period of the active vehicles on MuJoCo, then the task's kernels (compiled)."""
        t, cfg, p = self.task, self.task.config, self._prm
        assert self._mj is not None
        lo, hi = p[:, dynamics.P.thrust_min, None], p[:, dynamics.P.thrust_max, None]
        thrust = lo + 0.5 * (np.clip(actions, -1.0, 1.0) + 1.0) * (hi - lo)   # task.action_to_thrust
        ids = np.flatnonzero(active)
        self._mj.step(thrust, nstep=cfg.substeps, ids=ids)
        self._x[:, :dynamics.MEASURED] = self._mj.state
        self._x[:, dynamics.S.T_port:dynamics.S.T_stbd + 1] = self._mj.thrust
        args = (ids.astype(np.int64), self._x, self._st, *t.kernel_args, cfg.control_period,
                self._gout, self._obs, self._reward, self.status)
        _task_many(*args)  # pyright: ignore[reportCallIssue]

    def close_extras(self, **kwargs) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    @property
    def progress(self) -> np.ndarray:
        """Furthest arc length reached in each sub-environment's episode [m]."""
        return self._st[:, STATE.index.s_max].copy()


@njit(cache=True)
def _task_many(ids, x, st, path, gprm, gnom, cfg, period, gout, obs, reward, status):
    """The task's target, observation, reward and status of vehicles `ids` after a plant step."""
    for i in ids:
        reward[i], status[i] = task_step(i, x, st, path, gprm, gnom, cfg, period, gout, obs)


@njit(cache=True)
def _observe_many(ids, x, st, path, gprm, gnom, cfg, gout, obs):
    for i in ids:
        task_observe(i, x, st, path, gprm, gnom, cfg, gout, obs)


@njit(cache=True, nogil=True)
def _vector_step(lo, hi, active, x, actions, prm, lag, current, st, path, gprm, gnom, cfg, dt, substeps, period,
                 gout, obs, reward, status):
    """One control step of the `active` vehicles among lo..hi-1: thrusts from the actions, `substeps`
    RK4 steps of dt (auv_mj.physics.dynamics.rk4_step, no disturbance force), then the task's target,
    observation, reward and status."""
    for i in range(lo, hi):
        if not active[i]:
            continue
        p = prm[i]
        t_port = action_to_thrust(actions[i, 0], p[dynamics.P.thrust_min], p[dynamics.P.thrust_max])
        t_stbd = action_to_thrust(actions[i, 1], p[dynamics.P.thrust_min], p[dynamics.P.thrust_max])
        for _ in range(substeps):
            dynamics.rk4_step(x[i], p, lag, dt, t_port, t_stbd, current[i, 0], current[i, 1], 0.0, 0.0, 0.0)
        reward[i], status[i] = task_step(i, x, st, path, gprm, gnom, cfg, period, gout, obs)
