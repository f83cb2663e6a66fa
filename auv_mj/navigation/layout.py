"""The navigation filter's packed arrays, each declared once (`auv_mj.layout.Layout`).

`STATE` is the filter's state vector (docs/model.md §8.2): the vehicle's pose and body velocity over
ground, the ocean current, the gyro bias and the clone of the position at the ping time of the
position fix in flight (the delayed-state augmentation of §8.4). The covariance is the
``(STATE.size, STATE.size)`` matrix of the same order. `SENSORS` holds a run's sensor and filter
constants (including its per-seed draws), `DRAWS` one control update's random numbers, `MEMORY` the
sensors' own state between updates and `ACC` the accumulated statistics of the ``navigation``
block of ``metrics.json``.
"""

from __future__ import annotations

from auv_mj.layout import Layout

__all__ = ["STATE", "SENSORS", "DRAWS", "NORMALS", "UNIFORMS", "MEMORY", "ACC", "REJECT_LIMIT"]

#: fixes rejected in a row after which the next fix is accepted without the gate (recovery from a
#: filter that has become overconfident; docs/model.md §8.4)
REJECT_LIMIT = 3

#: filter state: x, y [m], psi [rad], u, v [m/s] (body, over ground), r [rad/s], current (V_x, V_y)
#: [m/s] (inertial), gyro bias [rad/s], clone of (x, y) at the ping time of the fix in flight [m]
STATE = Layout("navigation_state", ("x", "y", "psi", "u", "v", "r", "current_x", "current_y", "gyro_bias",
                                    "x_ping", "y_ping"))

#: per-run constants: sample spacing of each sensor [control updates], noise levels (SI units),
#: the per-seed biases, dropout probabilities, the fix delay [updates], gates (chi-square quantiles
#: for 1 and 2 degrees of freedom), process-noise densities, the prior's 1-sigma and the initial
#: estimate's error (drawn per seed, plus the configured offset)
SENSORS = Layout("navigation_sensors", (
    "compass_every", "compass_sigma", "compass_bias", "compass_dropout",
    "gyro_every", "gyro_sigma", "gyro_bias0", "gyro_walk", "gyro_dropout",
    "dvl_every", "dvl_fraction", "dvl_floor", "dvl_dropout", "dvl_outage_p", "dvl_outage_updates",
    "fix_every", "fix_sigma", "fix_delay", "fix_dropout", "fix_outlier_p", "fix_outlier_sigma", "fix_enabled",
    "fix_off_t0", "fix_off_t1",
    "gate1", "gate2",
    "q_position", "q_heading", "q_velocity", "q_yaw_rate", "q_current",
    "p0_position", "p0_heading", "p0_velocity", "p0_yaw_rate", "p0_current", "p0_bias",
    "e0_x", "e0_y", "e0_psi", "e0_u", "e0_v", "e0_r"))

#: one control update's random numbers of one run: unit normals, then uniforms on [0, 1)
NORMALS = ("n_compass", "n_gyro", "n_walk", "n_dvl_u", "n_dvl_v", "n_fix_x", "n_fix_y", "n_out_x", "n_out_y")
UNIFORMS = ("u_compass", "u_gyro", "u_dvl", "u_outage", "u_outage_len", "u_fix", "u_outlier")
DRAWS = Layout("navigation_draws", NORMALS + UNIFORMS)

#: the sensors' and filter's memory between updates: the thrusts commanded at the last update [N]
#: (the model input of the next prediction), the true gyro bias [rad/s], the DVL outage left
#: [updates], the fix in flight (pending flag, measured position, arrival update, outlier flag),
#: the time of the last accepted fix [s], whether the filter has started, and this update's fix
#: (1.0 if one arrived; its NIS, whether it was rejected, its measurement) for the log, and the
#: number of fixes rejected in a row (after `REJECT_LIMIT` the next one is taken ungated)
MEMORY = Layout("navigation_memory", ("thrust_port", "thrust_stbd", "gyro_bias", "outage_left", "fix_pending",
                                      "fix_z_x", "fix_z_y", "fix_arrival", "fix_outlier", "last_fix_t", "started",
                                      "fix_now", "fix_nis", "fix_rejected", "fix_x", "fix_y", "fix_rejects_in_row"))

#: accumulated statistics (metrics.json ``navigation``): updates, sums and maxima of the position
#: [m] and heading [rad] errors of the estimate the autopilot used, the NEES of (x, y, psi), fixes
#: accepted / rejected / lost, outliers drawn and rejected, the longest time without a fix [s], and
#: per sensor the sum of the accepted measurements' NIS, their number and the rejected ones
ACC = Layout("navigation_acc", (
    "n", "sum_pos2", "max_pos", "sum_psi2", "max_psi", "sum_nees", "n_nees",
    "fixes", "fixes_rejected", "fixes_lost", "outliers", "outliers_rejected", "longest_gap", "dvl_lost",
    "nis_compass", "n_compass", "rej_compass", "nis_gyro", "n_gyro", "rej_gyro", "nis_dvl", "n_dvl", "rej_dvl",
    "nis_fix", "n_fix"))
