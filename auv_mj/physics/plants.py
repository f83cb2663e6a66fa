"""The two plants behind one interface: MuJoCo (`MujocoPlant`) and the analytic ODE (`AnalyticPlant`).

Both step ``n`` vehicles together (a single run is ``n = 1``), with the thruster commands held
constant over each call to `Plant.step` (zero-order hold over ``nstep`` physics steps of ``dt``).

State convention (docs/conventions.md): ``state`` is an ``(n, 6)`` array of
``(x, y, psi, u, v, r)``: inertial position [m], continuous heading [rad], body velocities
[m/s, m/s, rad/s]. Thrust commands are ``(n, 2)`` arrays ``(T_port, T_stbd)`` [N], saturated per
thruster by the plant. Disturbances are body-frame generalised forces ``(X, Y, N)``; the current is
an inertial-frame water velocity ``(V_x, V_y)``; both are held until set again.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence

import mujoco
import numpy as np
from mujoco import batch as mj_batch
from numba import njit
from scipy.integrate import solve_ivp

from auv_mj.physics import dynamics, hydro
from auv_mj.physics import model as mjmodel
from auv_mj.physics.dynamics import MEASURED, STATE, S
from auv_mj.physics.vehicle import VehicleParams

__all__ = ["Plant", "MujocoPlant", "AnalyticPlant", "make_plant", "PLANTS"]

PLANTS = ("mujoco", "analytic")
BATCH_THREADING_MIN = 16   # below this many vehicles one thread is faster (docs/architecture.md)


def _as_param_list(params: VehicleParams | Sequence[VehicleParams], n: int) -> list[VehicleParams]:
    plist = [params] * n if isinstance(params, VehicleParams) else list(params)
    if len(plist) != n:
        raise ValueError(f"need 1 or {n} parameter sets (got {len(plist)})")
    return plist


def _rows(a, n: int, width: int, name: str) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.shape == (width,):
        arr = np.broadcast_to(arr, (n, width))
    if arr.shape != (n, width):
        raise ValueError(f"{name} must have shape ({n}, {width}) or ({width},) (got {arr.shape})")
    return arr


class Plant(abc.ABC):
    """``n`` vehicles with a common time step ``dt`` [s].

    Attributes
    ----------
    n : int
    dt : float
    params : list of VehicleParams
        The *true* plant parameters of each vehicle.
    """

    kind: str

    def __init__(self, params: VehicleParams | Sequence[VehicleParams], n: int = 1, dt: float = mjmodel.DEFAULT_DT):
        if n < 1:
            raise ValueError("n must be >= 1")
        if not dt > 0:
            raise ValueError("dt must be > 0")
        self.n, self.dt = int(n), float(dt)
        self.params = _as_param_list(params, self.n)
        self.prm = dynamics.param_vector(self.params)   # (n, NPARAM)
        self.lag = bool(self.params[0].thruster_tau > 0)
        if any((p.thruster_tau > 0) != self.lag for p in self.params):
            raise ValueError("all vehicles of a batch must have a thruster lag, or none")

    @abc.abstractmethod
    def reset(self, state=None) -> None:
        """Set every vehicle to `state` ((n, 6) or (6,); default at rest at the origin), t = 0,
        thrust, current and disturbance zero."""

    @abc.abstractmethod
    def step(self, thrust_cmd, nstep: int = 1, ids: np.ndarray | None = None) -> None:
        """Advance vehicles `ids` (default all) by `nstep` steps with `thrust_cmd` (n, 2) held."""

    @property
    @abc.abstractmethod
    def state(self) -> np.ndarray:
        """(n, 6) copy of (x, y, psi, u, v, r)."""

    @property
    @abc.abstractmethod
    def thrust(self) -> np.ndarray:
        """(n, 2) thrusts being applied (saturated; after the lag, if any) [N]."""

    @property
    @abc.abstractmethod
    def time(self) -> np.ndarray:
        """(n,) simulation time of each vehicle [s]."""

    @abc.abstractmethod
    def set_current(self, current) -> None:
        """Inertial-frame current (n, 2) or (2,) [m/s]."""

    @abc.abstractmethod
    def set_disturbance(self, tau_e) -> None:
        """Body-frame disturbance force (X, Y, N), (n, 3) or (3,) [N, N, N m]."""

    def saturate(self, thrust_cmd: np.ndarray) -> np.ndarray:
        """(n, 2) commands clipped to each vehicle's thrust limits."""
        lo, hi = self.prm[:, dynamics.P.thrust_min], self.prm[:, dynamics.P.thrust_max]
        return np.clip(thrust_cmd, lo[:, None], hi[:, None])


class MujocoPlant(Plant):
    """The MuJoCo plant: ``mujoco.batch.Batch`` over the model of ``auv_mj.physics.model``.

    The hydrodynamics that MuJoCo does not model come from the native passive callback
    (``auv_mj/physics/_hydro.c``), which runs in Batch's C threads. Per-vehicle parameters (e.g. for
    parameter uncertainty) go into per-simulation copies of the model fields listed by
    `auv_mj.physics.model.plant_fields`; the current into a per-simulation ``opt.wind``; the disturbance into
    ``userdata``.

    Parameters
    ----------
    params : VehicleParams or sequence of n
    n : int
    dt : float
        Physics time step [s].
    integrator : {"RK4", "euler", "implicitfast"}
    nthread : int or None
        Batch threads; default 1 below `BATCH_THREADING_MIN` vehicles, else all cores.
    """

    kind = "mujoco"

    def __init__(self, params, n: int = 1, dt: float = mjmodel.DEFAULT_DT, integrator: str = "RK4",
                 nthread: int | None = None):
        super().__init__(params, n, dt)
        hydro.install()
        self.integrator = integrator
        self.model = mjmodel.build_model(self.params[0], self.dt, integrator)
        if nthread is None:
            nthread = 1 if self.n < BATCH_THREADING_MIN else 0
        self.batch = mj_batch.Batch(self.model, nsim=self.n, nthread=nthread)
        if any(p != self.params[0] for p in self.params):
            fields = {name: self.batch.expand(name) for name in mjmodel.plant_fields(self.params[0], self.model)}
            for i, p in enumerate(self.params):
                mjmodel.write_plant_fields(fields, i, p, self.model)
        self._qpos = self.batch.bind("qpos")
        self._qvel = self.batch.bind("qvel")
        self._ctrl = self.batch.bind("ctrl")
        self._act = self.batch.bind("act") if self.lag else None
        self._userdata = self.batch.bind("userdata")
        self._time = self.batch.bind("time")
        self._wind = None
        self.reset()

    def reset(self, state=None) -> None:
        self.batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
        s = np.zeros((self.n, MEASURED)) if state is None else _rows(state, self.n, MEASURED, "state")
        c, sn = np.cos(s[:, S.psi]), np.sin(s[:, S.psi])
        self._qpos[:] = s[:, S.x:S.psi + 1]
        self._qvel[:, 0] = c * s[:, S.u] - sn * s[:, S.v]
        self._qvel[:, 1] = sn * s[:, S.u] + c * s[:, S.v]
        self._qvel[:, 2] = s[:, S.r]
        self._ctrl[:] = 0.0
        self._userdata[:] = 0.0
        if self._wind is not None:
            self._wind[:] = 0.0

    def step(self, thrust_cmd, nstep: int = 1, ids=None) -> None:
        self._ctrl[:] = _rows(thrust_cmd, self.n, 2, "thrust_cmd")
        self.batch.step(ids=ids, nstep=int(nstep))

    @property
    def state(self) -> np.ndarray:
        return _body_state(self._qpos, self._qvel)

    @property
    def thrust(self) -> np.ndarray:
        if self.lag:
            return self._act.copy()  # pyright: ignore[reportOptionalMemberAccess]
        return self.saturate(self._ctrl)

    @property
    def time(self) -> np.ndarray:
        return self._time.copy()

    def set_current(self, current) -> None:
        if self._wind is None:
            self._wind = self.batch.expand("opt.wind")
        self._wind[:, 0:2] = _rows(current, self.n, 2, "current")
        self._wind[:, 2] = 0.0

    def set_disturbance(self, tau_e) -> None:
        self._userdata[:] = _rows(tau_e, self.n, 3, "tau_e")


@njit(cache=True)
def _body_state(qpos, qvel):
    """(x, y, psi, u, v, r) from MuJoCo's (x, y, psi) and world-frame velocities."""
    n = qpos.shape[0]
    out = np.empty((n, MEASURED))
    for i in range(n):
        c, s = math.cos(qpos[i, 2]), math.sin(qpos[i, 2])
        out[i, S.x], out[i, S.y], out[i, S.psi] = qpos[i, 0], qpos[i, 1], qpos[i, 2]
        out[i, S.u] = c * qvel[i, 0] + s * qvel[i, 1]
        out[i, S.v] = -s * qvel[i, 0] + c * qvel[i, 1]
        out[i, S.r] = qvel[i, 2]
    return out


class AnalyticPlant(Plant):
    """The analytic plant: `auv_mj.physics.dynamics.state_derivative` integrated with fixed-step RK4.

    Parameters
    ----------
    params : VehicleParams or sequence of n
    n : int
    dt : float
        Integration step [s].
    method : {"rk4", "solve_ivp"}
        ``"solve_ivp"`` integrates each hold interval with SciPy's DOP853 at tight tolerances (the
        reference for cross-checks; slow).
    rtol, atol : float
        Tolerances for ``"solve_ivp"``.
    """

    kind = "analytic"

    def __init__(self, params, n: int = 1, dt: float = mjmodel.DEFAULT_DT, method: str = "rk4",
                 rtol: float = 1e-11, atol: float = 1e-11):
        super().__init__(params, n, dt)
        if method not in ("rk4", "solve_ivp"):
            raise ValueError("method must be 'rk4' or 'solve_ivp'")
        self.method, self.rtol, self.atol = method, rtol, atol
        self._x = np.zeros((self.n, STATE.size if self.lag else MEASURED))
        self._t = np.zeros(self.n)
        self._cmd = np.zeros((self.n, 2))
        self._current = np.zeros((self.n, 2))
        self._tau_e = np.zeros((self.n, 3))

    def reset(self, state=None) -> None:
        self._x[:] = 0.0
        if state is not None:
            self._x[:, :MEASURED] = _rows(state, self.n, MEASURED, "state")
        self._t[:] = 0.0
        self._cmd[:] = 0.0
        self._current[:] = 0.0
        self._tau_e[:] = 0.0

    def step(self, thrust_cmd, nstep: int = 1, ids=None) -> None:
        self._cmd[:] = _rows(thrust_cmd, self.n, 2, "thrust_cmd")
        active = np.ones(self.n, dtype=bool)
        if ids is not None:
            active[:] = False
            active[np.asarray(ids)] = True
        if self.method == "rk4":
            dynamics.batch_rk4(self._x, self._cmd, self.prm, self._current, self._tau_e, self.dt, int(nstep), active)
        else:
            sel = np.flatnonzero(active)
            shape = (sel.size, self._x.shape[1])
            args = (self._cmd[sel], self.prm[sel], self._current[sel], self._tau_e[sel])
            fun = lambda t, y: dynamics.batch_state_derivative(y.reshape(shape), *args).ravel()  # noqa: E731
            sol = solve_ivp(fun, (0.0, self.dt * nstep), self._x[sel].ravel(), method="DOP853",
                            rtol=self.rtol, atol=self.atol)
            self._x[sel] = sol.y[:, -1].reshape(shape)
        self._t[active] += self.dt * nstep

    @property
    def state(self) -> np.ndarray:
        return self._x[:, :MEASURED].copy()

    @property
    def thrust(self) -> np.ndarray:
        if self.lag:
            return self._x[:, S.T_port:S.T_stbd + 1].copy()
        return self.saturate(self._cmd)

    @property
    def time(self) -> np.ndarray:
        return self._t.copy()

    def set_current(self, current) -> None:
        self._current[:] = _rows(current, self.n, 2, "current")

    def set_disturbance(self, tau_e) -> None:
        self._tau_e[:] = _rows(tau_e, self.n, 3, "tau_e")


def make_plant(kind: str, params, n: int = 1, dt: float = mjmodel.DEFAULT_DT, **options) -> Plant:
    """A plant by name: ``"mujoco"`` or ``"analytic"``."""
    if kind == "mujoco":
        return MujocoPlant(params, n=n, dt=dt, **options)
    if kind == "analytic":
        return AnalyticPlant(params, n=n, dt=dt, **options)
    raise ValueError(f"plant must be one of {PLANTS} (got {kind!r})")
