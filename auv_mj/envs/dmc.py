"""A dm_control environment: path following with the flat-fish AUV (suite-style Physics + Task).

``load(path="paper-ellipse")`` returns a ``dm_control.rl.control.Environment`` on the same MuJoCo
model and native hydrodynamics as the rest of auv-mj, for RL agents and for interactive use.

Action (``action_spec`` comes from the actuators' ``ctrlrange``)
    ``[T_port, T_stbd]`` [N], each in [thrust_min, thrust_max] (±150 N for the default vehicle).
Observation (``OrderedDict``)
    ============== ===== ==================================================================
    path_errors    (2,)  along-track s1 and cross-track y1 [m] at the virtual target (path frame)
    heading_error  (2,)  sin and cos of psi - psi_F [-] (smooth in the angle)
    velocity       (3,)  body velocities u, v [m/s], r [rad/s]
    curvature      (1,)  path curvature at the target [1/m]
    speed_error    (1,)  u - U_d [m/s]
    ============== ===== ==================================================================
Reward
    ``tolerance(|y1|, bounds=(0, 0.25 m), margin=5 m) * tolerance(u - U_d, (-0.1, 0.1), margin=0.5)``,
    in [0, 1] (dm_control.utils.rewards).
Episode
    Starts on the path at the origin with a random lateral offset (±`INIT_OFFSET` m), heading error
    (±`INIT_HEADING` rad) and the design speed, drawn from the task's seeded ``random``; ends at
    `time_limit`. The virtual target advances with the Lapierre-Soetanto law
    s_dot = U cos(psi + beta - psi_F) + k_s s1, integrated at the control step by the project's
    guidance (`auv_mj.guidance.laws.Guidance`, the same kernel as the autopilot's).
Scripted policy
    `AutopilotPolicy` drives the task with the project's autopilot (`auv_mj.loop.autopilot`), e.g.
    as a baseline for agents: the same commands as `auv-mj run` for the same states.
"""

from __future__ import annotations

import collections
import math
import os

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np  # noqa: E402

from auv_mj.envs import require_dm_control  # noqa: E402

require_dm_control()   # one line saying what is missing where dm-control is not installed (Python >= 3.13)
from dm_control import mujoco as dm_mujoco  # noqa: E402
from dm_control.mujoco import wrapper as dm_wrapper  # noqa: E402
from dm_control.rl import control  # noqa: E402
from dm_control.suite import base  # noqa: E402
from dm_control.utils import rewards  # noqa: E402

from auv_mj.guidance import paths  # noqa: E402
from auv_mj.guidance.laws import Guidance, GuidanceConfig  # noqa: E402
from auv_mj.guidance.path_table import PathTable, lookup, path_frame  # noqa: E402
from auv_mj.physics import hydro  # noqa: E402
from auv_mj.physics import model as mjmodel  # noqa: E402
from auv_mj.physics.vehicle import load_vehicle  # noqa: E402

__all__ = ["Physics", "PathFollowing", "AutopilotPolicy", "load"]

_DEFAULT_TIME_LIMIT = 120.0   # [s]
_CONTROL_TIMESTEP = 0.05      # [s], 5 physics steps
INIT_OFFSET = 3.0             # [m]
INIT_HEADING = 0.5            # [rad]
TARGET_GAIN = 0.5             # k_s [1/s]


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
    """Follow a path at the speed `speed` (see the module docstring for the spec)."""

    def __init__(self, path, speed: float = 1.0, random=None, vehicle=None):
        self._table = PathTable.from_path(path)
        self._speed = float(speed)
        nominal = vehicle if vehicle is not None else load_vehicle()
        self._guidance = Guidance(self._table, GuidanceConfig(speed=self._speed, k_s=TARGET_GAIN), nominal, 1,
                                  _CONTROL_TIMESTEP)
        super().__init__(random=random)

    @property
    def s(self) -> float:
        """Arc length of the virtual target [m]."""
        return float(self._guidance.s[0])

    def initialize_episode(self, physics):
        x0, y0, psi0 = self._table.evaluate(0.0)[:3]
        offset = self.random.uniform(-INIT_OFFSET, INIT_OFFSET)
        heading = psi0 + self.random.uniform(-INIT_HEADING, INIT_HEADING)
        physics.data.qpos[:] = [x0 - offset * math.sin(psi0), y0 + offset * math.cos(psi0), heading]
        physics.data.qvel[:] = [self._speed * math.cos(heading), self._speed * math.sin(heading), 0.0]
        self._guidance.reset()
        super().initialize_episode(physics)

    def _frame(self, physics):
        x, y, psi, u, v, r = physics.body_state()
        px, py, psi_f, kappa, _ = lookup(self._table.data, self._table.ds, self._table.length,
                                        self._table.closed, self._table.turn, self.s)
        s1, y1 = path_frame(x, y, px, py, psi_f)
        return s1, y1, psi - psi_f, kappa, (u, v, r)

    def after_step(self, physics):
        # advance the virtual target (Lapierre-Soetanto law) over the control step just taken
        self._guidance.update(physics.body_state()[None, :], np.zeros(1))

    def get_observation(self, physics):
        s1, y1, dpsi, kappa, nu = self._frame(physics)
        return collections.OrderedDict(
            path_errors=np.array([s1, y1]),
            heading_error=np.array([math.sin(dpsi), math.cos(dpsi)]),
            velocity=np.array(nu),
            curvature=np.array([kappa]),
            speed_error=np.array([nu[0] - self._speed]),
        )

    def get_reward(self, physics):
        _, y1, _, _, nu = self._frame(physics)
        on_path = rewards.tolerance(abs(y1), bounds=(0.0, 0.25), margin=5.0)
        at_speed = rewards.tolerance(nu[0] - self._speed, bounds=(-0.1, 0.1), margin=0.5)
        return float(on_path * at_speed)


class AutopilotPolicy:
    """A dm_control policy ``action = policy(time_step)`` that flies the task with the autopilot.

    Parameters
    ----------
    env : control.Environment from `load`
    scenario : auv_mj.loop.scenario.Scenario
        Guidance, controller, gains and allocation (its control period must be the task's).

    The autopilot measures the true body state from ``env.physics`` and restarts at every first
    time step of an episode.
    """

    def __init__(self, env: control.Environment, scenario):
        from auv_mj.loop.autopilot import Autopilot

        if abs(scenario.control_period - env.control_timestep()) > 1e-12:
            raise ValueError(f"the scenario's control period {scenario.control_period} s is not the task's "
                             f"{env.control_timestep()} s")
        self.env = env
        self.autopilot = Autopilot.from_scenarios([scenario])
        self.last = None

    def __call__(self, time_step) -> np.ndarray:
        if time_step.first():
            self.autopilot.reset()
        self.last = self.autopilot.command(self.env.physics.body_state()[None, :])
        return self.last.thrust[0].copy()


def load(path: str = "paper-ellipse", vehicle: str = "flatfish-185", speed: float = 1.0,
         time_limit: float = _DEFAULT_TIME_LIMIT, random=None) -> control.Environment:
    """The path-following environment on a built-in path (or a `auv_mj.guidance.paths.Path`)."""
    hydro.install()
    model = mjmodel.build_model(load_vehicle(vehicle))
    physics = Physics.from_model(dm_wrapper.MjModel(model))
    path_obj = paths.make_path(path) if isinstance(path, str) else path
    task = PathFollowing(path_obj, speed=speed, random=random, vehicle=load_vehicle(vehicle))
    return control.Environment(physics, task, time_limit=time_limit, control_timestep=_CONTROL_TIMESTEP)
