"""Standard open-loop manoeuvres (ITTC-style) for a twin-thruster vehicle, on either plant.

A twin-thruster hull has no rudder: the "rudder" of these tests is a differential thrust ``dT``
about a common-mode thrust ``T0`` per thruster, ``T_port = T0 - dT``, ``T_stbd = T0 + dT``, which
gives ``F_u = 2 T0`` and a yaw moment ``N = 2 b dT`` (positive: to port, counter-clockwise).

Inputs (`ManeuverInputs`; ``auv-mj maneuver --thrust/--thrust-fraction/--moment/--moment-fraction``)
are by default scaled to the vehicle's limits: ``T0 = 0.5 T_max`` (half the forward thrust), and
the moment as a fraction of the largest one available at that T0, ``N_max = 2 b min(T_max - T0,
T0 - T_min)``: 1.0 for the turning circle (ITTC's "maximum rudder"), 0.5 for the zig-zag and the
heading-change tests (ITTC's 20° of a 35° rudder is 0.57).

Every manoeuvre but the surge step starts from an **approach run**: the vehicle at the steady
speed of F_u = 2 T0 on a straight course heading +x, with the thrusters (and their first-order lag,
if the vehicle has one) already at T0 — the plant is run straight at T0 until speed and thrust are
steady to 1e-9 before t = 0, so a thruster lag does not make the approach decelerate. Positions
are logged relative to the execute point.

Manoeuvres and their summaries (ITTC Recommended Procedures 7.5-04-02-01, definitions in
``turning_summary`` and ``zigzag_summary``)
---------------------------------------------------------------------------------------------
turning-circle
    ``+dT`` at t = 0, held. Advance (distance along the approach course, from the execute point,
    when the heading has changed by 90°), transfer (across it, at 90°), tactical diameter (across
    it at 180°), steady turning diameter (least-squares circle through the steady part), steady
    speed, yaw rate and drift angle.
zigzag
    20°/20° by default: ``+dT`` until the heading has changed by +20°, then ``-dT`` until -20°,
    and so on. Switches are the samples at which the command reverses (t = 0, the execute, is not
    one). The overshoot angle after a switch is how far the heading goes beyond the switching
    heading in the direction of the previous command; the period is the time between two switches
    in the same direction; also the time to the first switch.
surge-step
    From rest, a step of ``T0`` on both thrusters: steady speed, its analytic value (the positive
    root of X_u u + X_uu u|u| = F_u), the 63 % time constant and the 10-90 % rise time.

The 185 kg flat-fish set is directionally unstable above about 0.68 m/s (docs/model.md
§1.2): even a small differential thrust gives a tight steady turn, and the zig-zag overshoots are
large. That is the model, not a bug; it is why the heading loop must stabilise the vehicle.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from auv_mj.errors import ConfigError
from auv_mj.physics.dynamics import S
from auv_mj.physics.plants import Plant

__all__ = ["MANEUVERS", "ManeuverResult", "ManeuverInputs", "run_maneuver", "STATE_COLUMNS",
           "zigzag_summary", "zigzag_switches", "turning_summary", "steady_turning_radius"]

STATE_COLUMNS = ("t", "x", "y", "psi", "u", "v", "r", "thrust_port", "thrust_stbd")
THRUST_FRACTION = 0.5       # default T0 / T_max
MOMENT_FRACTION = {"turning-circle": 1.0, "zigzag": 0.5, "surge-step": 0.0}   # default N / N_max(T0)
ZIGZAG_ANGLE = np.deg2rad(20.0)
_APPROACH_TOL = 1e-9        # approach run: |du| [m/s] and |thrust - T0| [N] below this count as steady
_APPROACH_MAX = 600.0       # [s] longest approach run


@dataclass(frozen=True)
class Maneuver:
    name: str
    duration: float   # default duration [s]
    description: str


MANEUVERS = {
    "turning-circle": Maneuver("turning-circle", 120.0, "steady turn under a held differential thrust"),
    "zigzag": Maneuver("zigzag", 120.0, "20/20 zig-zag with differential thrust"),
    "surge-step": Maneuver("surge-step", 60.0, "surge speed response to a thrust step from rest"),
}


@dataclass(frozen=True)
class ManeuverInputs:
    """Thrust T0 per thruster [N] and yaw moment N = 2 b dT [N m] of a manoeuvre, checked against
    the vehicle's limits (see the module docstring).

    Build with `resolve`: give at most one of ``thrust`` / ``thrust_fraction`` and of ``moment`` /
    ``moment_fraction``; the rest default.
    """

    thrust: float
    moment: float
    differential: float     # dT [N]

    @classmethod
    def resolve(cls, name: str, params, thrust: float | None = None, thrust_fraction: float | None = None,
                moment: float | None = None, moment_fraction: float | None = None) -> ManeuverInputs:
        t_min, t_max, b = params.thrust_min, params.thrust_max, params.lever_arm
        if thrust is not None and thrust_fraction is not None:
            raise ConfigError("give --thrust or --thrust-fraction, not both")
        if moment is not None and moment_fraction is not None:
            raise ConfigError("give --moment or --moment-fraction, not both")
        if thrust_fraction is not None:
            if not 0 < thrust_fraction <= 1:
                raise ConfigError(f"--thrust-fraction must be in (0, 1] of thrust_max = {t_max:g} N "
                                  f"(got {thrust_fraction})")
            thrust = thrust_fraction * t_max
        elif thrust is None:
            thrust = THRUST_FRACTION * t_max
        elif not 0 < thrust <= t_max:
            raise ConfigError(f"--thrust must be in (0, {t_max:g}] N per thruster for {params.name} (got {thrust})")
        n_max = 2 * b * min(t_max - thrust, thrust - t_min)
        if moment_fraction is not None:
            if not -1 <= moment_fraction <= 1:
                raise ConfigError(f"--moment-fraction must be in [-1, 1] of N_max = {n_max:.4g} N m "
                                  f"(got {moment_fraction})")
            moment = moment_fraction * n_max
        elif moment is None:
            moment = MOMENT_FRACTION[name] * n_max
        elif not abs(moment) <= n_max * (1 + 1e-12):
            raise ConfigError(f"--moment must be in [-{n_max:.4g}, {n_max:.4g}] N m at {thrust:g} N per thruster "
                              f"(thrust limits [{t_min:g}, {t_max:g}] N, lever arm {b:g} m; got {moment})")
        if name != "surge-step" and moment == 0:
            raise ConfigError(f"--moment must be non-zero for {name}")
        assert thrust is not None and moment is not None
        return cls(float(thrust), float(moment), float(moment) / (2 * b))


@dataclass
class ManeuverResult:
    """A manoeuvre's time history (columns of `STATE_COLUMNS`) and its summary figures."""

    name: str
    plant: str
    vehicle: str
    dt: float
    columns: dict[str, np.ndarray]
    summary: dict[str, object]


def _crossing_time(t: np.ndarray, signal: np.ndarray, level: float) -> float | None:
    """First time `signal` reaches `level` (linear interpolation), or None."""
    above = signal >= level
    idx = np.flatnonzero(above)
    if idx.size == 0:
        return None
    k = idx[0]
    if k == 0:
        return float(t[0])
    f = (level - signal[k - 1]) / (signal[k] - signal[k - 1])
    return float(t[k - 1] + f * (t[k] - t[k - 1]))


def _interp_at(t: np.ndarray, values: np.ndarray, when: float | None) -> float | None:
    return None if when is None else float(np.interp(when, t, values))


def _steady_window(t: np.ndarray, fraction: float = 0.25) -> np.ndarray:
    """Mask of the last `fraction` of the run, used for steady-state figures."""
    return t >= t[-1] - fraction * (t[-1] - t[0])


def turning_summary(cols) -> dict:
    """ITTC turning-circle figures from a track that starts at the execute point heading +x.

    advance      x displacement when |psi - psi_0| reaches 90° (along the approach course)
    transfer     |y| displacement at 90° (across it)
    tactical     |y| displacement at 180°
    steady       diameter of the least-squares (Kasa) circle through the last quarter of the run,
                 and U/|r| from the mean steady speed and yaw rate (the two agree once steady)
    """
    t, x, y, psi = cols["t"], cols["x"], cols["y"], cols["psi"]
    turn = np.abs(psi - psi[0])
    t90, t180 = _crossing_time(t, turn, np.pi / 2), _crossing_time(t, turn, np.pi)
    steady = _steady_window(t)
    U = np.hypot(cols["u"], cols["v"])
    r_ss = float(np.mean(cols["r"][steady]))
    U_ss = float(np.mean(U[steady]))
    xs, ys = x[steady], y[steady]
    A = np.column_stack([2 * xs, 2 * ys, np.ones_like(xs)])
    cx, cy, k = np.linalg.lstsq(A, xs**2 + ys**2, rcond=None)[0]
    radius_fit = float(np.sqrt(k + cx**2 + cy**2))
    return {
        "advance_m": _interp_at(t, x - x[0], t90),
        "transfer_m": _interp_at(t, np.abs(y - y[0]), t90),
        "tactical_diameter_m": _interp_at(t, np.abs(y - y[0]), t180),
        "time_to_90deg_s": t90,
        "time_to_180deg_s": t180,
        "steady_turning_diameter_m": 2 * radius_fit,
        "steady_turning_diameter_kinematic_m": 2 * U_ss / abs(r_ss) if r_ss != 0 else None,
        "steady_speed_mps": U_ss,
        "steady_yaw_rate_radps": r_ss,
        "steady_drift_angle_rad": float(np.mean(np.arctan2(cols["v"], cols["u"])[steady])),
    }


def zigzag_switches(psi: np.ndarray, angle: float, first: int = +1) -> list[tuple[int, int]]:
    """The zig-zag's command reversals on a heading trace: ``[(k, sign_before), ...]``.

    The command starts at `first` (+1: turn to port, the sign of the yaw moment). A switch happens
    at the first sample k at which ``sign (psi_k - psi_0) >= angle`` for the current command sign;
    the command then reverses. `run_maneuver` applies exactly this rule sample by sample, so the
    switches read off a logged trace are the ones the run made.
    """
    dpsi = np.asarray(psi, float) - float(psi[0])
    out, sign = [], (1 if first >= 0 else -1)
    for k in range(len(dpsi)):
        if sign * dpsi[k] >= angle:
            out.append((k, sign))
            sign = -sign
    return out


def zigzag_summary(t: np.ndarray, psi: np.ndarray, angle: float, first: int = +1) -> dict:
    """ITTC zig-zag figures of a heading trace (the switches from `zigzag_switches`).

    overshoot angle n    after switch n (made when the heading reached ``s angle``, s the sign of
                         the command before it): ``max over [t_n, t_{n+1}] of s (psi - psi_0) - angle``
                         in degrees; the last switch counts only if the heading turned back
                         before the end of the trace
    period               t_{n+2} - t_n, between switches in the same direction
    time to first switch t_1 (from the execute at t = 0)
    """
    t, psi = np.asarray(t, float), np.asarray(psi, float)
    dpsi = psi - psi[0]
    sw = zigzag_switches(psi, angle, first)
    times = [float(t[k]) for k, _ in sw]
    overshoots = []
    for n, (k, sign) in enumerate(sw):
        end = sw[n + 1][0] if n + 1 < len(sw) else len(t) - 1
        seg = sign * dpsi[k:end + 1]
        j = int(np.argmax(seg))
        if n + 1 >= len(sw) and j >= len(seg) - 1:
            break  # still turning at the end of the run: the excursion is not complete
        overshoots.append(float(np.rad2deg(seg[j] - angle)))
    periods = [times[n + 2] - times[n] for n in range(len(times) - 2)]
    return {
        "angle_deg": float(np.rad2deg(angle)),
        "switch_times_s": times,
        "time_to_first_switch_s": times[0] if times else None,
        "overshoot_angles_deg": overshoots,
        "first_overshoot_deg": overshoots[0] if overshoots else None,
        "second_overshoot_deg": overshoots[1] if len(overshoots) > 1 else None,
        "periods_s": periods,
        "period_s": periods[0] if periods else None,
    }


def _surge_summary(cols, params, T0: float) -> dict:
    t, u = cols["t"], cols["u"]
    steady = _steady_window(t, 0.1)
    u_ss = float(np.mean(u[steady]))
    theory = params.steady_surge_speed(2 * T0)
    t10, t63, t90 = (_crossing_time(t, u, f * u_ss) for f in (0.1, 1 - np.exp(-1), 0.9))
    return {
        "steady_speed_mps": u_ss,
        "steady_speed_theory_mps": theory,
        "time_constant_s": t63,
        "rise_time_10_90_s": None if t10 is None or t90 is None else t90 - t10,
    }


def _approach(plant: Plant, T0: float) -> np.ndarray:
    """Run straight at T0 from the steady speed until speed and (lagged) thrust are steady; the
    state at the end, with the heading and yaw rate exactly 0 (symmetric thrust keeps them so)."""
    p = plant.params[0]
    plant.reset([0.0, 0.0, 0.0, p.steady_surge_speed(2 * T0), 0.0, 0.0])
    if not plant.lag:
        return plant.state[0]
    cmd = np.array([[T0, T0]])
    chunk = max(int(round(1.0 / plant.dt)), 1)
    prev = plant.state[0, 3]
    for _ in range(int(_APPROACH_MAX)):
        plant.step(cmd, nstep=chunk)
        u = plant.state[0, 3]
        if abs(u - prev) < _APPROACH_TOL and np.all(np.abs(plant.thrust[0] - T0) < _APPROACH_TOL):
            break
        prev = u
    return plant.state[0]


def run_maneuver(name: str, plant: Plant, duration: float | None = None, inputs: ManeuverInputs | None = None,
                 zigzag_angle: float = ZIGZAG_ANGLE) -> ManeuverResult:
    """Run manoeuvre `name` on vehicle 0 of `plant` (``plant.n`` must be 1), logging every step.

    Parameters
    ----------
    name : one of `MANEUVERS`
    plant : Plant
    duration : float, optional
        Simulated time after the execute [s]; default per manoeuvre.
    inputs : ManeuverInputs, optional
        T0 and N; default scaled to the vehicle's limits (`ManeuverInputs.resolve`).
    zigzag_angle : float
        Heading change that triggers each zig-zag switch [rad].
    """
    if name not in MANEUVERS:
        raise ValueError(f"unknown manoeuvre {name!r} (one of {sorted(MANEUVERS)})")
    if plant.n != 1:
        raise ValueError("manoeuvres run one vehicle")
    duration = MANEUVERS[name].duration if duration is None else float(duration)
    p = plant.params[0]
    inputs = inputs or ManeuverInputs.resolve(name, p)
    nsteps = int(round(duration / plant.dt))
    T0, dT = inputs.thrust, abs(inputs.differential)
    first = 1 if inputs.differential >= 0 else -1       # the first command: to port for N > 0
    if name == "surge-step":
        plant.reset()
        origin = np.zeros(6)
    else:
        origin = _approach(plant, T0)
    log = np.empty((nsteps + 1, len(STATE_COLUMNS)))
    sign = first
    for k in range(nsteps + 1):
        s = plant.state[0]
        if name == "zigzag" and sign * (s[S.psi] - origin[S.psi]) >= zigzag_angle:   # the rule of zigzag_switches
            sign = -sign
        cmd = np.array([[T0, T0]]) if name == "surge-step" else np.array([[T0 - sign * dT, T0 + sign * dT]])
        # thrust applied from t_k on: the lag state at t_k, or the saturated command
        applied = plant.thrust[0] if plant.lag else plant.saturate(cmd)[0]
        log[k] = (k * plant.dt, s[S.x] - origin[S.x], s[S.y] - origin[S.y], *s[S.psi:], *applied)
        if k < nsteps:
            plant.step(cmd)
    cols = {c: log[:, i] for i, c in enumerate(STATE_COLUMNS)}
    if name == "turning-circle":
        summary = turning_summary(cols)
    elif name == "zigzag":
        summary = zigzag_summary(cols["t"], cols["psi"], zigzag_angle, first)
    else:
        summary = _surge_summary(cols, p, T0)
    approach = {} if name == "surge-step" else {"approach_speed_mps": float(origin[3])}
    summary = {"maneuver": name, "plant": plant.kind, "vehicle": p.name, "duration_s": duration,
               "dt_s": plant.dt, "thrust_per_thruster_N": T0, "differential_thrust_N": inputs.differential,
               "yaw_moment_Nm": inputs.moment, **approach, **summary}
    return ManeuverResult(name, plant.kind, p.name, plant.dt, cols, summary)


@functools.lru_cache(maxsize=64)
def steady_turning_radius(params, speed: float, dt: float = 0.01, duration: float = 60.0) -> float:
    """The vehicle's tightest steady turning radius [m] at approach speed `speed` [m/s].

    The turning circle on the analytic plant with T0 chosen for a steady `speed` and the largest
    yaw moment available at that T0 (`ManeuverInputs`, moment fraction 1): the radius of the
    least-squares circle through the last quarter of `duration`, sampled every 0.1 s. Cached per
    (vehicle, speed); ~10 ms. Raises ConfigError if the thrusters cannot hold `speed`.
    """
    from auv_mj.physics.plants import AnalyticPlant

    T0 = 0.5 * (params.X_u * speed + params.X_uu * speed * abs(speed))
    if not 0 < T0 < params.thrust_max:
        raise ConfigError(f"{params.name} cannot hold {speed:g} m/s: it needs {T0:.4g} N per thruster "
                          f"(thrust_max {params.thrust_max:g} N)", key="guidance.speed")
    inputs = ManeuverInputs.resolve("turning-circle", params, thrust=T0, moment_fraction=1.0)
    plant = AnalyticPlant(params, dt=dt)
    _approach(plant, T0)
    cmd = np.array([[T0 - inputs.differential, T0 + inputs.differential]])
    chunk = max(int(round(0.1 / dt)), 1)
    n = int(duration / (chunk * dt))
    xy = np.empty((n, 2))
    for k in range(n):
        plant.step(cmd, nstep=chunk)
        xy[k] = plant.state[0, :2]
    xs, ys = xy[3 * n // 4:, 0], xy[3 * n // 4:, 1]
    A = np.column_stack([2 * xs, 2 * ys, np.ones_like(xs)])
    cx, cy, k = np.linalg.lstsq(A, xs**2 + ys**2, rcond=None)[0]
    return float(np.sqrt(k + cx**2 + cy**2))
