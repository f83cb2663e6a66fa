"""A dm_control environment: path following with the flat-fish AUV (suite-style Physics + Task).

``load(path="paper-ellipse")`` returns a ``dm_control.rl.control.Environment`` on the same MuJoCo
model and native hydrodynamics as the rest of auv-mj. Action, observation, reward and episode end
are those of `auv_mj.envs.task` (shared with the Gymnasium and vector environments):

- action ``[a_port, a_stbd]`` in [-1, 1] (BoundedArray), mapped to the thrust limits;
- observation an ``OrderedDict`` of BoundedArrays: path_errors (2,), heading_error (2,),
  velocity (3,), curvature (1,), speed_error (1,);
- reward in [0, 1] for new progress along the path, scaled down by cross-track and heading error;
- the episode ends with discount 0 when the vehicle leaves the corridor, with discount 1 at the end of
  the path (or after `laps` laps of a closed one) or at `time_limit`.

Each episode draws its start and, with `randomization`, its true vehicle and current
(`auv_mj.envs.randomization`) from the task's seeded ``random``; the drawn vehicle is written into the
MuJoCo model with the same fields the batch plant uses (`auv_mj.physics.model.plant_fields`).

Rendering: ``env.physics.render(240, 320, camera_id="tracking")`` shows the hull from a camera that
follows it. The OpenGL backend is the user's ``MUJOCO_GL`` (e.g. ``egl`` on a headless machine,
``osmesa`` with libosmesa6, ``glfw`` with a display); this module does not set it.
"""

from __future__ import annotations

import collections
import math

import numpy as np

from auv_mj.envs import require_dm_control

require_dm_control()   # one line saying what is missing where dm-control is not installed (Python >= 3.13)
from dm_control import mujoco as dm_mujoco  # noqa: E402
from dm_control.mujoco import wrapper as dm_wrapper  # noqa: E402
from dm_control.rl import control  # noqa: E402
from dm_control.suite import base  # noqa: E402
from dm_env import specs  # noqa: E402

from auv_mj.envs.randomization import Randomization  # noqa: E402
from auv_mj.envs.task import (  # noqa: E402
    FAILED,
    FINISHED,
    OBS_GROUPS,
    OBSERVATION,
    RUNNING,
    STATE,
    PathTask,
    TaskConfig,
    action_to_thrust,
    episode_generator,
    task_observe,
    task_step,
    thrust_to_action,
)
from auv_mj.guidance import paths  # noqa: E402
from auv_mj.physics import hydro  # noqa: E402
from auv_mj.physics import model as mjmodel  # noqa: E402
from auv_mj.physics.dynamics import S  # noqa: E402
from auv_mj.physics.vehicle import load_vehicle  # noqa: E402

__all__ = ["Physics", "PathFollowing", "AutopilotPolicy", "load", "CAMERA"]

_DEFAULT_TIME_LIMIT = 120.0   # [s]
CAMERA = "tracking"           # the camera that follows the hull (mjcf/flatfish.xml)


class Physics(dm_mujoco.Physics):
    """MuJoCo physics of the flat-fish with named domain quantities."""

    def body_state(self) -> np.ndarray:
        """(x, y, psi, u, v, r): inertial position [m], heading [rad], body velocities."""
        q, qd = self.data.qpos, self.data.qvel
        c, s = math.cos(q[2]), math.sin(q[2])
        return np.array([q[0], q[1], q[2], c * qd[0] + s * qd[1], -s * qd[0] + c * qd[1], qd[2]])

    def thrust(self) -> np.ndarray:
        """Thrusts being applied (saturated) [N]."""
        return self.named.data.actuator_force[list(mjmodel.THRUSTERS)].copy()


class PathFollowing(base.Task):
    """Follow a path (see `auv_mj.envs.task` for the definition of the task).

    Parameters
    ----------
    task : PathTask
    random : int, numpy.random.RandomState or None
        Seed of the episodes (dm_control convention).

    Attributes
    ----------
    status : {RUNNING, FAILED, FINISHED}
        How the last step ended (auv_mj.envs.task).
    params, current
        The true vehicle and current of the episode.
    """

    def __init__(self, task: PathTask, random=None):
        self.task = task
        self._state = np.zeros((1, 6))
        self._st = np.zeros((1, len(STATE)))
        self._gout = task.guidance_output(1)
        self._obs = np.zeros((1, len(OBSERVATION)))
        self._reward = 0.0
        self.status = RUNNING
        self.params, self.current = task.nominal, np.zeros(2)
        super().__init__(random=random)

    # -- specs ------------------------------------------------------------------------------
    def action_spec(self, physics):
        return specs.BoundedArray((2,), np.float64, -1.0, 1.0, name="thrust_port,thrust_stbd")

    def observation_spec(self, physics):
        out, j = collections.OrderedDict(), 0
        for name, fields in OBS_GROUPS:
            k = len(fields)
            out[name] = specs.BoundedArray((k,), np.float64, self.task.low[j:j + k], self.task.high[j:j + k],
                                           name=name)
            j += k
        return out

    # -- episode ----------------------------------------------------------------------------
    def initialize_episode(self, physics):
        state, self.params, self.current = self.task.draw_episode(episode_generator(self.random))
        model = physics.model.ptr
        for name, (index, value) in mjmodel.plant_fields(self.params, model).items():
            getattr(model, name)[index] = value
        model.opt.wind[:2] = self.current
        psi = state[S.psi]
        c, s = math.cos(psi), math.sin(psi)
        physics.data.qpos[:] = state[S.x:S.psi + 1]
        physics.data.qvel[:] = [c * state[S.u] - s * state[S.v], s * state[S.u] + c * state[S.v], state[S.r]]
        self._st[:] = 0.0
        self._state[0] = state
        self._reward, self.status = 0.0, RUNNING
        self._run(physics, reset=True)
        # base.Task.initialize_episode would call after_step (to colour geoms by reward), which here
        # would advance the virtual target before the first action: not delegated

    def before_step(self, action, physics):
        a = np.asarray(action, dtype=float)
        p = self.params
        physics.set_control([action_to_thrust(a[0], p.thrust_min, p.thrust_max),
                             action_to_thrust(a[1], p.thrust_min, p.thrust_max)])

    def after_step(self, physics):
        self._reward, self.status = self._run(physics, reset=False)

    def _run(self, physics, reset: bool):
        self._state[0] = physics.body_state()
        t = self.task
        args = (0, self._state, self._st, *t.kernel_args)
        if reset:
            task_observe(*args, self._gout, self._obs)  # pyright: ignore[reportCallIssue]
            return 0.0, RUNNING
        return task_step(*args, t.config.control_period, self._gout, self._obs)  # pyright: ignore[reportCallIssue]

    # -- what the agent gets ----------------------------------------------------------------
    def get_observation(self, physics):
        out, j = collections.OrderedDict(), 0
        for name, fields in OBS_GROUPS:
            out[name] = self._obs[0, j:j + len(fields)].copy()
            j += len(fields)
        return out

    def get_reward(self, physics):
        return float(self._reward)

    def get_termination(self, physics):
        if self.status == FAILED:
            return 0.0
        if self.status == FINISHED:
            return 1.0
        return None

    @property
    def s(self) -> float:
        """Arc length of the virtual target [m]."""
        return float(self._st[0, STATE.index.s])

    @property
    def progress(self) -> float:
        """Furthest arc length reached by the target in this episode [m]."""
        return float(self._st[0, STATE.index.s_max])


class AutopilotPolicy:
    """A dm_control policy ``action = policy(time_step)`` that flies the task with the autopilot.

    Parameters
    ----------
    env : control.Environment from `load`
    scenario : auv_mj.loop.scenario.Scenario
        Guidance, controller, gains and allocation (its control period must be the task's).

    The autopilot (`auv_mj.loop.autopilot`, the one of ``auv-mj run``) measures the true body state
    from ``env.physics`` and restarts at every first time step of an episode; the thrusts it commands
    (``last.thrust``, [N]) are returned as the action in [-1, 1]. With the scenario's navigation
    filter on (docs/model.md §8) it flies on the filter's estimate instead: the sensors sample the
    true state and the same `nav_step` as ``auv-mj run`` fuses them (restarted with the episode).
    For the Gymnasium environments see `auv_mj.envs.scripted_policies.AutopilotPolicy`.
    """

    def __init__(self, env: control.Environment, scenario):
        from auv_mj.loop.autopilot import Autopilot

        if abs(scenario.control_period - env.control_timestep()) > 1e-12:
            raise ValueError(f"the scenario's control period {scenario.control_period} s is not the task's "
                             f"{env.control_timestep()} s")
        self.env = env
        self.scenario = scenario
        self.autopilot = Autopilot.from_scenarios([scenario])
        self.last = None
        self._nav_start()

    def _nav_start(self) -> None:
        from auv_mj.navigation.runtime import NavigationRuns

        s = self.scenario
        self.nav = NavigationRuns([s.navigation], [s.seed], self.autopilot.config.nominal, s.control_period)
        self._k = 0

    def __call__(self, time_step) -> np.ndarray:
        if time_step.first():
            self.autopilot.reset()
            self._nav_start()
        meas = self.env.physics.body_state()[None, :]
        if self.nav.on:
            meas = self.nav.estimate(self._k, meas)
            self._k += 1
        self.last = self.autopilot.command(meas)
        if self.nav.on:
            self.nav.command(self.last.thrust)
        p = self.autopilot.nominal
        return thrust_to_action(self.last.thrust[0], p.thrust_min, p.thrust_max)


def load(path="paper-ellipse", vehicle: str = "flatfish-185", speed: float = 1.0,
         time_limit: float = _DEFAULT_TIME_LIMIT, random=None, randomization: Randomization | None = None,
         config: TaskConfig | None = None) -> control.Environment:
    """The path-following environment.

    Parameters
    ----------
    path : str or auv_mj.guidance.path_base.Path
        A built-in path name (``auv-mj list``) or a path object.
    vehicle : str
        Vehicle name or file (nominal model).
    speed : float
        Design speed U_d [m/s] (ignored when `config` is given).
    time_limit : float
        Episode truncation [s].
    random : int, RandomState or None
        Seed of the episodes.
    randomization : Randomization, optional
        Per-episode vehicle and current; default `Randomization()` (+-20 % coefficients, no current).
        `auv_mj.envs.randomization.NOMINAL` switches it off.
    config : TaskConfig, optional
    """
    hydro.install()
    cfg = config if config is not None else TaskConfig(speed=speed)
    nominal = load_vehicle(vehicle)
    model = mjmodel.build_model(nominal, dt=cfg.dt)
    physics = Physics.from_model(dm_wrapper.MjModel(model))
    path_obj = paths.make_path(path) if isinstance(path, str) else path
    task = PathFollowing(PathTask(path_obj, cfg, nominal, randomization or Randomization()), random=random)
    return control.Environment(physics, task, time_limit=time_limit, control_timestep=cfg.control_period)
