"""Standard open-loop manoeuvres (ITTC-style) for a twin-thruster vehicle, on either plant.

A twin-thruster hull has no rudder: the "rudder" of these tests is a differential thrust ``dT``
about a common-mode thrust ``T0`` per thruster, ``T_port = T0 - dT``, ``T_stbd = T0 + dT``, which
gives ``F_u = 2 T0`` and a yaw moment ``N = 2 b dT`` (positive: to port, counter-clockwise).

Manoeuvres
----------
turning-circle
    From a steady straight run at the approach speed, apply ``+dT`` at t = 0 and hold it.
    Summary: advance and transfer at 90° heading change, tactical diameter at 180°, steady turning
    diameter, steady speed, yaw rate and drift angle (ITTC 7.5-04-02-01 definitions).
zigzag
    20°/20° by default: ``+dT`` until the heading has changed by +20°, then ``-dT`` until -20°, and so
    on. Summary: the overshoot angles (heading excursion beyond ±20° after each switch), the times of
    the switches, and the period.
surge-step
    From rest, a step of ``T0`` on both thrusters. Summary: steady speed, the analytic steady speed
    (positive root of X_u u + X_uu u|u| = F_u), the 63 % time constant and the 10-90 % rise time.

The 185 kg flat-fish set is directionally unstable above about 0.68 m/s (docs/model.md
§1.2): even a small differential thrust gives a tight steady turn, and the zig-zag overshoots are
large. That is the model, not a bug; it is why the heading loop must stabilise the vehicle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from auv_mj.physics.plants import Plant

__all__ = ["MANEUVERS", "ManeuverResult", "run_maneuver", "STATE_COLUMNS"]

STATE_COLUMNS = ("t", "x", "y", "psi", "u", "v", "r", "thrust_port", "thrust_stbd")
APPROACH_THRUST = 85.0      # N per thruster: F_u = 170 N, a steady 1.00 m/s for the 185 kg set
DIFFERENTIAL_THRUST = 10.0  # N, the "rudder" of turning circle and zig-zag: N = 2 b dT = 6 N m
ZIGZAG_ANGLE = np.deg2rad(20.0)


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


def _turning_summary(cols, b: float, dT: float) -> dict:
    t, x, y, psi = cols["t"], cols["x"], cols["y"], cols["psi"]
    turn = np.abs(psi - psi[0])
    t90, t180 = _crossing_time(t, turn, np.pi / 2), _crossing_time(t, turn, np.pi)
    # advance: along the approach heading (x), transfer: across it (y), both from the execute point
    steady = _steady_window(t)
    U = np.hypot(cols["u"], cols["v"])
    r_ss = float(np.mean(cols["r"][steady]))
    U_ss = float(np.mean(U[steady]))
    # steady diameter from a least-squares circle through the steady part of the track (Kasa fit)
    xs, ys = x[steady], y[steady]
    A = np.column_stack([2 * xs, 2 * ys, np.ones_like(xs)])
    cx, cy, k = np.linalg.lstsq(A, xs**2 + ys**2, rcond=None)[0]
    radius_fit = float(np.sqrt(k + cx**2 + cy**2))
    return {
        "differential_thrust_N": dT,
        "yaw_moment_Nm": 2 * b * dT,
        "advance_m": _interp_at(t, np.abs(x - x[0]), t90),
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


def _zigzag_summary(cols, switches: list[tuple[float, int]], angle: float, dT: float) -> dict:
    t, dpsi = cols["t"], cols["psi"] - cols["psi"][0]
    overshoots = []
    for k, (ts, sign) in enumerate(switches):
        t_next = switches[k + 1][0] if k + 1 < len(switches) else t[-1]
        window = (t >= ts) & (t <= t_next)
        if not window.any() or k + 1 >= len(switches):
            break  # the last excursion may be cut short by the end of the run
        extreme = dpsi[window].max() if sign > 0 else -dpsi[window].min()
        overshoots.append(float(np.rad2deg(extreme - angle)))
    times = [float(ts) for ts, _ in switches]
    period = float(times[2] - times[0]) if len(times) >= 3 else None
    return {
        "angle_deg": float(np.rad2deg(angle)),
        "differential_thrust_N": dT,
        "switch_times_s": times,
        "overshoot_angles_deg": overshoots,
        "first_overshoot_deg": overshoots[0] if overshoots else None,
        "second_overshoot_deg": overshoots[1] if len(overshoots) > 1 else None,
        "period_s": period,
    }


def _surge_summary(cols, plant: Plant, T0: float) -> dict:
    t, u = cols["t"], cols["u"]
    steady = _steady_window(t, 0.1)
    u_ss = float(np.mean(u[steady]))
    theory = plant.params[0].steady_surge_speed(2 * T0)
    t10, t63, t90 = (_crossing_time(t, u, f * u_ss) for f in (0.1, 1 - np.exp(-1), 0.9))
    return {
        "thrust_per_thruster_N": T0,
        "steady_speed_mps": u_ss,
        "steady_speed_theory_mps": theory,
        "time_constant_s": t63,
        "rise_time_10_90_s": None if t10 is None or t90 is None else t90 - t10,
    }


def run_maneuver(name: str, plant: Plant, duration: float | None = None,
                 approach_thrust: float = APPROACH_THRUST,
                 differential_thrust: float = DIFFERENTIAL_THRUST,
                 zigzag_angle: float = ZIGZAG_ANGLE) -> ManeuverResult:
    """Run manoeuvre `name` on vehicle 0 of `plant` (``plant.n`` must be 1), logging every step.

    Parameters
    ----------
    name : one of `MANEUVERS`
    plant : Plant
    duration : float, optional
        Simulated time [s]; default per manoeuvre.
    approach_thrust, differential_thrust : float
        T0 and dT per thruster [N] (see the module docstring).
    zigzag_angle : float
        Heading change that triggers each zig-zag switch [rad].
    """
    if name not in MANEUVERS:
        raise ValueError(f"unknown manoeuvre {name!r} (one of {sorted(MANEUVERS)})")
    if plant.n != 1:
        raise ValueError("manoeuvres run one vehicle")
    duration = MANEUVERS[name].duration if duration is None else float(duration)
    p = plant.params[0]
    nsteps = int(round(duration / plant.dt))
    T0, dT = approach_thrust, differential_thrust
    if name == "surge-step":
        plant.reset()
    else:
        plant.reset([0.0, 0.0, 0.0, p.steady_surge_speed(2 * T0), 0.0, 0.0])
    log = np.empty((nsteps + 1, len(STATE_COLUMNS)))
    sign, switches = +1, [(0.0, +1)]
    for k in range(nsteps + 1):
        s = plant.state[0]
        if name == "zigzag" and sign * s[2] >= zigzag_angle:  # the initial heading is 0
            sign = -sign
            switches.append((k * plant.dt, sign))
        cmd = np.array([[T0, T0]]) if name == "surge-step" else np.array([[T0 - sign * dT, T0 + sign * dT]])
        # thrust applied from t_k on: the lag state at t_k, or the saturated command
        applied = plant.thrust[0] if plant.lag else plant.saturate(cmd)[0]
        log[k] = (k * plant.dt, *s, *applied)
        if k < nsteps:
            plant.step(cmd)
    cols = {c: log[:, i] for i, c in enumerate(STATE_COLUMNS)}
    if name == "turning-circle":
        summary = _turning_summary(cols, p.lever_arm, dT)
    elif name == "zigzag":
        summary = _zigzag_summary(cols, switches, zigzag_angle, dT)
    else:
        summary = _surge_summary(cols, plant, T0)
    summary = {"maneuver": name, "plant": plant.kind, "vehicle": p.name, "duration_s": duration,
               "dt_s": plant.dt, **summary}
    return ManeuverResult(name, plant.kind, p.name, plant.dt, cols, summary)
