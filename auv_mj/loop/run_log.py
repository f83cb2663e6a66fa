"""The trajectory log: one row per control update and run (``trajectory.csv``), declared once.

`LOG` names the columns (the contract's base and closed-loop columns, then extras); `record_row`
fills one row from the true state, the autopilot output and the environment, for the reference
loop (`auv_mj.loop.simulation`) and the compiled loop (`auv_mj.loop.compiled`) alike.
"""

from __future__ import annotations

from numba import njit

from auv_mj.layout import Layout
from auv_mj.loop.autopilot import OUTPUT
from auv_mj.physics.dynamics import STATE

_X = STATE.index   # the plant state by name

__all__ = ["LOG", "NAV_COLUMNS", "record_row"]

#: the navigation columns (auv_mj.navigation.runtime.nav_record): the estimate the autopilot used,
#: its 1-sigma and x-y covariance, the current and gyro-bias estimates, the NEES of (x, y, psi), and
#: the position fix that arrived at this update (NaN otherwise), its NIS and whether it was rejected
NAV_COLUMNS = ("x_hat", "y_hat", "psi_hat", "u_hat", "v_hat", "r_hat", "x_hat_sd", "y_hat_sd", "psi_hat_sd",
               "xy_hat_cov", "current_x_hat", "current_y_hat", "gyro_bias_hat", "nees", "fix_x", "fix_y", "fix_nis",
               "fix_rejected")
#: trajectory.csv columns: the contract's base and closed-loop columns, then extras
LOG = Layout("trajectory", ("t", "x", "y", "psi", "u", "v", "r", "thrust_port", "thrust_stbd",
                            "s", "x_e", "y_e", "psi_d", "u_d", "F_u", "N", "sigma",
                            "e_psi", "r_d", "x_t", "y_t", "F_u_applied", "N_applied", "saturated",
                            "tau_x", "tau_y", "tau_n", "current_x", "current_y") + NAV_COLUMNS)
_L, _A = LOG.index, OUTPUT.index


@njit(cache=True)
def record_row(row, t, state, a, thrust_port, thrust_stbd, s1, y1, tau_e, current):
    """One `LOG` row: time, true state (6,), autopilot output `a` (OUTPUT), the thrusts delivered to
    the plant [N] (the commanded ones unless a thruster is impaired), true errors, environment."""
    row[_L.t] = t
    row[_L.x], row[_L.y], row[_L.psi] = state[_X.x], state[_X.y], state[_X.psi]
    row[_L.u], row[_L.v], row[_L.r] = state[_X.u], state[_X.v], state[_X.r]
    row[_L.thrust_port], row[_L.thrust_stbd] = thrust_port, thrust_stbd
    row[_L.s], row[_L.x_e], row[_L.y_e], row[_L.psi_d], row[_L.u_d] = a[_A.s], s1, y1, a[_A.psi_d], a[_A.u_d]
    row[_L.F_u], row[_L.N], row[_L.sigma], row[_L.e_psi] = a[_A.F_u], a[_A.N], a[_A.sigma], a[_A.e]
    row[_L.r_d], row[_L.x_t], row[_L.y_t] = a[_A.r_d], a[_A.x_t], a[_A.y_t]
    row[_L.F_u_applied], row[_L.N_applied], row[_L.saturated] = a[_A.F_u_applied], a[_A.N_applied], a[_A.saturated]
    row[_L.tau_x], row[_L.tau_y], row[_L.tau_n] = tau_e[0], tau_e[1], tau_e[2]
    row[_L.current_x], row[_L.current_y] = current[0], current[1]
