"""The path-following RL task, defined once for every environment (dm_control, Gymnasium, vector).

The three environments differ only in how they step the vehicle (MuJoCo through dm_control, or the
analytic plant inside a compiled loop); what the agent sees, what it is rewarded for and when an
episode ends are the compiled functions of this module.

Control step
    Every `TaskConfig.control_period` T the action is held while the plant takes
    T / dt physics steps. The **action** is ``a = (a_port, a_stbd)`` in [-1, 1]^2, mapped linearly to
    the thrust limits: ``T_j = T_min + (a_j + 1) (T_max - T_min) / 2`` (`action_to_thrust`).
Virtual target
    The guidance's Serret-Frenet target (auv_mj.guidance.laws, the one implementation used by the
    autopilot): arc length s with s_dot = U cos(psi + beta - psi_F) + k_s s1, advanced by T after each
    control step from the state just reached.
Observation (`OBSERVATION`, float64, clipped to `observation_bounds`)
    ================ ===== ==================================================================
    path_errors      (2,)  along-track s1, cross-track y1 [m] (path frame at the target;
                           y1 > 0 to the left), within +-corridor
    heading_error    (2,)  sin and cos of psi - psi_F [-]
    velocity         (3,)  body velocities u, v [m/s] within +-`V_MAX`, r [rad/s] within +-`R_MAX`
    curvature        (1,)  path curvature at the target [1/m], within the path's largest |c_c|
    speed_error      (1,)  u - U_d [m/s]
    ================ ===== ==================================================================
Reward (in [0, 1])
    ``r = p (1 - w_y c(y1) - w_psi (1 - cos(psi - psi_F)) / 2)``,
    ``c(y1) = ln(1 + |y1| / y_0) / ln(1 + corridor / y_0)``: 0 on the path, 1 at the corridor's edge
    and increasing all the way (a penalty that saturated inside the corridor would leave an agent
    beyond it no reason to come back; the logarithm keeps the slope steep near the path),
    ``p = min(max(s_k+1 - s_max, 0) / (U_d T), 1)``: the **new ground** the target gained this step
    (s_max is the furthest arc length reached in the episode) as a fraction of what the design speed
    U_d covers in one step. Going backwards, standing still or re-covering ground earns nothing, and
    going faster than U_d earns no more. Cross-track and heading errors scale the progress down
    (w_y + w_psi <= 1 keeps r >= 0, so ending an episode early can never pay).
Episode end
    *failure* (discount 0) when |s1| or |y1| leaves the corridor or the state is not finite;
    *success* (discount 1) when s_max reaches the end of the path (open paths) or `laps` laps
    (closed paths); the environments truncate at their time limit.
Packed arrays (auv_mj.layout): `OBSERVATION` (the flat observation), `STATE` (per-vehicle task
state: the guidance's STATE, then s_max), `SETTINGS` (a `TaskConfig` as the kernels read it).

Start
    On the path at s = 0 with a lateral offset U(-init_offset, init_offset) [m], a heading error
    U(-init_heading, init_heading) [rad] and the design speed, then the vehicle and current of
    `auv_mj.envs.randomization` (draws in that order from the episode's Generator).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from auv_mj.config import check_range
from auv_mj.envs.randomization import Randomization
from auv_mj.guidance import laws
from auv_mj.guidance.laws import GuidanceConfig, guidance_update
from auv_mj.guidance.path_table import COLUMNS, PathTable
from auv_mj.layout import Layout
from auv_mj.physics.dynamics import S as _X  # the plant state by name
from auv_mj.physics.dynamics import param_vector
from auv_mj.physics.vehicle import VehicleParams

__all__ = ["TaskConfig", "PathTask", "OBSERVATION", "OBS_GROUPS", "STATE", "SETTINGS", "RUNNING", "FAILED",
           "FINISHED", "V_MAX", "R_MAX", "action_to_thrust", "thrust_to_action", "task_observe", "task_step",
           "episode_generator"]

#: observation groups (dm_control's OrderedDict keys) and their fields, in the flat vector's order
OBS_GROUPS = (("path_errors", ("s1", "y1")), ("heading_error", ("sin_heading_error", "cos_heading_error")),
              ("velocity", ("u", "v", "r")), ("curvature", ("kappa",)), ("speed_error", ("speed_error",)))
#: the flat observation vector (Gymnasium), field by field
OBSERVATION = Layout("rl_observation", (f for _, fields in OBS_GROUPS for f in fields))
#: per-vehicle task state: the guidance's STATE (target arc length s, law integral, derivative
#: filter), then the furthest arc length s_max reached in the episode [m]
STATE = laws.STATE + Layout("rl_progress", ("s_max",))   # s_max after every guidance field (6 of them since
# trajectory tracking added ref_speed, ref_accel; a change of laws.STATE needs this file's Numba cache
# refreshed, auv_mj.layout)
#: a TaskConfig (and the path's end and largest curvature) as the kernels read it
SETTINGS = Layout("rl_task", ("speed", "corridor", "end", "cross_track_scale", "cross_track_weight",
                              "heading_weight", "kappa_max"))
_OB, _ST, _C, _GO = OBSERVATION.index, STATE.index, SETTINGS.index, laws.OUTPUT.index
_NG = laws.STATE.size
RUNNING, FAILED, FINISHED = 0, 1, 2
V_MAX = 3.0   # [m/s] observation bound of u, v (the hull's top speed is ~1.4 m/s)
R_MAX = 2.0   # [rad/s] observation bound of r


@dataclass(frozen=True)
class TaskConfig:
    """Parameters of the path-following task (see the module docstring).

    Attributes
    ----------
    speed : float
        Design speed U_d [m/s], in (0, 2].
    corridor : float
        Half-width of the corridor around the target [m]: beyond it the episode fails.
    laps : float
        Closed paths end after this many laps (open paths at their end).
    cross_track_scale : float
        y_0 [m]: the scale of the cross-track penalty's logarithm (half of it at ~sqrt(y_0 corridor)).
    cross_track_weight, heading_weight : float
        w_y, w_psi >= 0 with w_y + w_psi <= 1.
    target_gain : float
        The virtual target's k_s [1/s].
    init_offset, init_heading : float
        Bounds of the initial lateral offset [m] and heading error [rad].
    control_period : float
        T [s]; dt : float, physics step [s] (T must be a multiple of dt).
    """

    speed: float = 1.0
    corridor: float = 10.0
    laps: float = 1.0
    cross_track_scale: float = 0.5
    cross_track_weight: float = 0.5
    heading_weight: float = 0.5
    target_gain: float = 0.5
    init_offset: float = 3.0
    init_heading: float = 0.5
    control_period: float = 0.05
    dt: float = 0.01

    def __post_init__(self):
        check_range("task.speed", self.speed, 0.0, 2.0, lo_open=True, unit="m/s")
        check_range("task.corridor", self.corridor, 0.0, 1000.0, lo_open=True, unit="m")
        check_range("task.laps", self.laps, 0.0, 1000.0, lo_open=True)
        check_range("task.cross_track_scale", self.cross_track_scale, 0.0, 1000.0, lo_open=True, unit="m")
        check_range("task.cross_track_weight", self.cross_track_weight, 0.0, 1.0)
        check_range("task.heading_weight", self.heading_weight, 0.0, 1.0 - self.cross_track_weight)
        check_range("task.target_gain", self.target_gain, 0.0, 10.0, lo_open=True, unit="1/s")
        check_range("task.init_offset", self.init_offset, 0.0, self.corridor, hi_open=True, unit="m")
        check_range("task.init_heading", self.init_heading, 0.0, math.pi, unit="rad")
        check_range("task.dt", self.dt, 0.0, 0.1, lo_open=True, unit="s")
        check_range("task.control_period", self.control_period, self.dt, 1.0, unit="s")
        if abs(self.control_period / self.dt - round(self.control_period / self.dt)) > 1e-9:
            from auv_mj.errors import ConfigError
            raise ConfigError(f"must be a multiple of dt = {self.dt} s (got {self.control_period})",
                              key="task.control_period")

    @property
    def substeps(self) -> int:
        return int(round(self.control_period / self.dt))


class PathTask:
    """The task on one path: the path table, the guidance settings, the packed config, the bounds.

    Parameters
    ----------
    path : auv_mj.guidance.path_base.Path or PathTable
    config : TaskConfig
    nominal : VehicleParams
        The nominal vehicle (thrust limits of the action map; the guidance's nominal model).
    randomization : Randomization
    """

    def __init__(self, path, config: TaskConfig, nominal: VehicleParams, randomization: Randomization):
        self.table = path if isinstance(path, PathTable) else PathTable.from_path(path)
        self.config, self.nominal, self.randomization = config, nominal, randomization
        gcfg = GuidanceConfig(speed=config.speed, k_s=config.target_gain)
        self.guidance_settings = gcfg.vector()
        self.guidance_nominal = param_vector(nominal)
        t = self.table
        end = t.length * config.laps if t.closed else t.length
        kmax = max(float(np.abs(t.data[:, COLUMNS.index.kappa]).max()) * 1.01, 1e-6)
        self.end = end
        self.packed = SETTINGS.pack(speed=config.speed, corridor=config.corridor, end=end,
                                    cross_track_scale=config.cross_track_scale,
                                    cross_track_weight=config.cross_track_weight,
                                    heading_weight=config.heading_weight, kappa_max=kmax)
        c, u_d = config.corridor, config.speed
        self.low = np.array([-c, -c, -1.0, -1.0, -V_MAX, -V_MAX, -R_MAX, -kmax, -V_MAX - u_d])
        self.high = np.array([c, c, 1.0, 1.0, V_MAX, V_MAX, R_MAX, kmax, V_MAX - u_d])

    def guidance_output(self, n: int) -> np.ndarray:
        """Scratch array for the guidance output of n vehicles."""
        return np.zeros((n, laws.OUTPUT.size))

    @property
    def kernel_args(self) -> tuple:
        """(path, guidance settings, guidance nominal model, task settings) for the kernels."""
        return self.table.arrays, self.guidance_settings, self.guidance_nominal, self.packed

    def draw_episode(self, rng: np.random.Generator) -> tuple[np.ndarray, VehicleParams, np.ndarray]:
        """(initial state (6,), true vehicle, current (2,)) of one episode (module docstring)."""
        cfg = self.config
        x0, y0, psi0 = self.table.evaluate(0.0)[:3]
        offset = rng.uniform(-cfg.init_offset, cfg.init_offset)
        heading = psi0 + rng.uniform(-cfg.init_heading, cfg.init_heading)
        state = np.array([x0 - offset * math.sin(psi0), y0 + offset * math.cos(psi0), heading, cfg.speed, 0.0, 0.0])
        params, current = self.randomization.sample(self.nominal, rng)
        return state, params, current


def episode_generator(random_state: np.random.RandomState) -> np.random.Generator:
    """The Generator of one episode, drawn from an environment's seeded RandomState (dm_control's
    ``task.random``), so that one seed gives the same sequence of episodes in every environment."""
    return np.random.Generator(np.random.PCG64(random_state.randint(0, 2**31 - 1, size=4)))


@njit(cache=True)
def action_to_thrust(a, t_min, t_max):
    """[-1, 1] -> [T_min, T_max] [N], linearly (a is clipped to [-1, 1] first)."""
    a = min(max(a, -1.0), 1.0)
    return t_min + 0.5 * (a + 1.0) * (t_max - t_min)


def thrust_to_action(thrust, t_min: float, t_max: float) -> np.ndarray:
    """Inverse of `action_to_thrust`: thrusts [N] (any shape) -> actions in [-1, 1]."""
    return np.clip(2.0 * (np.asarray(thrust, dtype=float) - t_min) / (t_max - t_min) - 1.0, -1.0, 1.0)


@njit(cache=True)
def _clip(value, lo, hi):
    return min(max(value, lo), hi)


@njit(cache=True)
def _observe(i, state, gout, cfg, obs):
    """Observation of vehicle i from its state and guidance output (module docstring), clipped."""
    o = obs[i]
    finite = True
    for j in range(6):
        finite = finite and math.isfinite(state[i, j])
    if not finite:
        for j in range(o.shape[0]):
            o[j] = 0.0
        o[_OB.cos_heading_error] = 1.0
        return
    g = gout[i]
    c, kmax = cfg[_C.corridor], cfg[_C.kappa_max]
    e = state[i, _X.psi] - g[_GO.psi_f]
    u = _clip(state[i, _X.u], -V_MAX, V_MAX)
    o[_OB.s1] = _clip(g[_GO.s1], -c, c)
    o[_OB.y1] = _clip(g[_GO.y1], -c, c)
    o[_OB.sin_heading_error] = math.sin(e)
    o[_OB.cos_heading_error] = math.cos(e)
    o[_OB.u] = u
    o[_OB.v] = _clip(state[i, _X.v], -V_MAX, V_MAX)
    o[_OB.r] = _clip(state[i, _X.r], -R_MAX, R_MAX)
    o[_OB.kappa] = _clip(g[_GO.kappa], -kmax, kmax)
    o[_OB.speed_error] = u - cfg[_C.speed]


@njit(cache=True)
def task_observe(i, state, st, path, gprm, gnom, cfg, gout, obs):
    """Observation of vehicle i (rows of state (n, 6|8), st (n, STATE), gout, obs) without
    advancing its target: the start of an episode."""
    guidance_update(state[i, :6], 0.0, st[i, :_NG], True, path, gprm, gnom, 0.0, gout[i])
    _observe(i, state, gout, cfg, obs)


@njit(cache=True)
def task_step(i, state, st, path, gprm, gnom, cfg, period, gout, obs):
    """After vehicle i's control step: the guidance update (target advanced by `period`), its
    observation, and (reward, status) with status RUNNING, FAILED or FINISHED (module docstring)."""
    guidance_update(state[i, :6], 0.0, st[i, :_NG], False, path, gprm, gnom, period, gout[i])
    _observe(i, state, gout, cfg, obs)
    g = gout[i]
    s1, y1 = g[_GO.s1], g[_GO.y1]
    s_new = st[i, _ST.s]
    gained = s_new - st[i, _ST.s_max]
    if gained > 0.0:
        st[i, _ST.s_max] = s_new
    else:
        gained = 0.0
    progress = min(gained / (cfg[_C.speed] * period), 1.0)
    c = cfg[_C.corridor]
    y0 = cfg[_C.cross_track_scale]
    cross = min(math.log1p(abs(y1) / y0) / math.log1p(c / y0), 1.0)
    heading = 0.5 * (1.0 - obs[i, _OB.cos_heading_error])          # (1 - cos(psi - psi_F)) / 2
    reward = progress * (1.0 - cfg[_C.cross_track_weight] * cross - cfg[_C.heading_weight] * heading)
    if not (abs(s1) <= c and abs(y1) <= c and math.isfinite(reward)):   # NaN fails here too
        return 0.0, FAILED
    if st[i, _ST.s_max] >= cfg[_C.end]:
        return reward, FINISHED
    return reward, RUNNING
