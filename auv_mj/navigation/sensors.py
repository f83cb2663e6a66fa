"""Sensor models and their per-seed draws (docs/model.md §8.1).

Each run draws from its own generators, ``SeedSequence(seed).spawn(8)``: child 6 gives the
per-update noise and event draws (`DRAWS`, drawn in blocks of `BLOCK` updates like the
disturbances), child 7 the once-per-run draws (gyro turn-on bias, compass bias, initial estimate
error). Children 0-5 are the disturbances' streams (`auv_mj.loop.disturbances`), so switching the
navigation on changes none of the plant's, current's, fault's or noise's numbers.

What each sensor returns at its sample times (k a multiple of its spacing in control updates):

    compass  z = wrap(psi + b_c + sigma_c n)             b_c constant per seed (not estimated)
    gyro     z = r + b_g + sigma_g n,                    b_g(k+1) = b_g(k) + sigma_w sqrt(T) n_w
    DVL      z = (u, v) + (sigma_f |U| + sigma_0) n      lost during bottom-lock outages and dropouts
    fix      z = (x, y)(t_ping) + sigma_p n (+ outlier_sigma n' with probability p_out), arriving
             `latency` after the ping; lost with probability `dropout`
"""

from __future__ import annotations

import functools
import math

import numpy as np

from auv_mj.loop.disturbances import BLOCK, seed_children
from auv_mj.navigation.config import NavigationConfig, updates_per_sample
from auv_mj.navigation.layout import DRAWS, NORMALS, SENSORS, UNIFORMS

__all__ = ["sensor_row", "block_draws", "generators", "N_STREAMS", "NOISE_STREAM", "ONCE_STREAM"]

N_STREAMS, NOISE_STREAM, ONCE_STREAM = 8, 6, 7


def _gen(seed: int, which: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(seed_children(int(seed), N_STREAMS)[which]))


@functools.lru_cache(maxsize=64)
def _gate(probability: float, dof: int) -> float:
    """The chi-square gate of `dof` degrees of freedom at `probability` (one SciPy call per value)."""
    from scipy.stats import chi2  # here: SciPy's stats take ~0.4 s to import; a run without the filter needs none

    return float(chi2.ppf(probability, dof))


def generators(seeds) -> list[np.random.Generator]:
    """The per-update generators of the runs (child `NOISE_STREAM` of each seed)."""
    return [_gen(s, NOISE_STREAM) for s in seeds]


def block_draws(gens: list[np.random.Generator]) -> np.ndarray:
    """The next `BLOCK` updates' draws of every run, (BLOCK, n, DRAWS.size) (`DRAWS` order)."""
    out = np.empty((BLOCK, len(gens), DRAWS.size))
    nn = len(NORMALS)
    for i, g in enumerate(gens):
        out[:, i, :nn] = g.standard_normal((BLOCK, nn))
        out[:, i, nn:] = g.random((BLOCK, len(UNIFORMS)))
    return out


def sensor_row(c: NavigationConfig, seed: int, period: float) -> tuple[np.ndarray, dict]:
    """The run's `SENSORS` row (constants and per-seed draws) and the draws as a dict for
    ``metrics.json`` (``draws.navigation``)."""
    s = c.sensors
    g = _gen(seed, ONCE_STREAM)
    n = g.standard_normal(8)
    gyro_bias0 = math.radians(s.gyro.bias_deg_s) * n[0]
    compass_bias = math.radians(s.compass.bias_deg) * n[1]
    p0 = (c.initial_position_sd, math.radians(c.initial_heading_sd_deg), c.initial_velocity_sd,
          math.radians(c.initial_yaw_rate_sd_deg))
    e0 = [p0[0] * n[2], p0[0] * n[3], p0[1] * n[4], p0[2] * n[5], p0[2] * n[6], p0[3] * n[7]]
    if c.initial_error is not None:   # a given error of (x, y, psi) instead of the drawn one
        e0[0], e0[1], e0[2] = c.initial_error[0], c.initial_error[1], math.radians(c.initial_error[2])
    fix_every = updates_per_sample(s.fix.rate, period, "navigation.sensors.fix.rate")
    dvl_every = updates_per_sample(s.dvl.rate, period, "navigation.sensors.dvl.rate")
    row = {
        "compass_every": updates_per_sample(s.compass.rate, period, "navigation.sensors.compass.rate"),
        "compass_sigma": math.radians(s.compass.sigma_deg), "compass_bias": compass_bias,
        "compass_dropout": s.compass.dropout,
        "gyro_every": updates_per_sample(s.gyro.rate, period, "navigation.sensors.gyro.rate"),
        "gyro_sigma": math.radians(s.gyro.sigma_deg_s), "gyro_bias0": gyro_bias0,
        "gyro_walk": math.radians(s.gyro.bias_walk), "gyro_dropout": s.gyro.dropout,
        "dvl_every": dvl_every, "dvl_fraction": s.dvl.sigma_fraction, "dvl_floor": s.dvl.sigma_floor,
        "dvl_dropout": s.dvl.dropout, "dvl_outage_p": 1.0 - math.exp(-s.dvl.outage_rate * dvl_every * period),
        "dvl_outage_updates": s.dvl.outage_duration / period,
        "fix_every": fix_every, "fix_sigma": s.fix.sigma,
        "fix_delay": min(int(round(s.fix.latency / period)), fix_every - 1), "fix_dropout": s.fix.dropout,
        "fix_outlier_p": s.fix.outlier_probability, "fix_outlier_sigma": s.fix.outlier_sigma,
        "fix_enabled": 1.0 if s.fix.enabled else 0.0, "fix_off_t0": s.fix.off_window[0],
        "fix_off_t1": s.fix.off_window[1],
        "gate1": _gate(c.gate_probability, 1), "gate2": _gate(c.gate_probability, 2),
        "q_position": c.q_position, "q_heading": math.radians(c.q_heading_deg), "q_velocity": c.q_velocity,
        "q_yaw_rate": math.radians(c.q_yaw_rate_deg), "q_current": c.q_current,
        "p0_position": p0[0], "p0_heading": p0[1], "p0_velocity": p0[2], "p0_yaw_rate": p0[3],
        "p0_current": c.initial_current_sd, "p0_bias": max(math.radians(s.gyro.bias_deg_s), 1e-9),
        "e0_x": e0[0], "e0_y": e0[1], "e0_psi": e0[2], "e0_u": e0[3], "e0_v": e0[4], "e0_r": e0[5]}
    doc = {"gyro_bias_initial": gyro_bias0, "compass_bias": compass_bias,
           "initial_error": {"x": e0[0], "y": e0[1], "psi": e0[2], "u": e0[3], "v": e0[4], "r": e0[5]}}
    return SENSORS.pack(row), doc


assert DRAWS.size == len(NORMALS) + len(UNIFORMS)
