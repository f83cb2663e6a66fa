"""Build the MuJoCo model of a vehicle from its parameters (MjSpec over ``mjcf/flatfish.xml``).

The MJCF file holds the structure (bodies, joints, sites, actuators, sensors, visuals); this module
writes every physical number from a `VehicleParams`, so changing a parameter file reconfigures the
model. After compilation it overwrites the fluid geom's virtual masses with the vehicle's identified
added-mass derivatives, which MuJoCo would otherwise compute from the ellipsoid's geometry.

Term by term (details in ``auv_mj/physics/_hydro.c``):

==========================  ==================================================================
rigid body m, I_z           ``<inertial>`` of the hull body
yaw added inertia -N_rdot   armature of the ``yaw`` hinge
C_A(nu_r) nu_r, Munk moment MuJoCo's ellipsoid fluid model, virtual mass (-X_udot, -Y_vdot),
                            ``fluidcoef = 0`` (no drag/lift), current via ``opt.wind``
-M_A nu_dot (surge, sway)   native passive callback (algebraic elimination)
D(nu_r) nu_r                native passive callback
thrust, saturation, lag     two ``general`` actuators on the stern sites; ``ctrlrange`` = limits;
                            ``dyntype = filter`` with the thruster time constant (RK4 integrates
                            it with the state; ``filterexact`` would make RK4 first order)
==========================  ==================================================================
"""

from __future__ import annotations

import copy
import dataclasses
import functools
from typing import Any

import mujoco
import numpy as np

from auv_mj import assets
from auv_mj.layout import Layout
from auv_mj.physics.vehicle import VehicleParams

__all__ = [
    "HULL", "THRUSTERS", "INTEGRATORS", "DEFAULT_DT", "FLUID_DENSITY",
    "build_spec", "build_model", "plant_fields", "write_plant_fields", "write_model_fields", "set_hydro_enabled",
    "PLANT_PARAMS", "structure_key",
]

MJCF_FILE = "flatfish.xml"
HULL = "hull"                                  # body and fluid geom
THRUSTERS = ("thruster_port", "thruster_stbd")  # actuator and site names, port first
JOINTS = ("x", "y", "yaw")                      # must be dofs 0, 1, 2 (checked)
NUMERIC = "auv_mj_hydro"                        # callback parameters, first numeric field
FLUID_DENSITY = 1025.0                          # sea water [kg/m^3]; scales the virtual masses only
DEFAULT_DT = 0.01                               # physics time step [s]
INTEGRATORS = {"RK4": mujoco.mjtIntegrator.mjINT_RK4, "euler": mujoco.mjtIntegrator.mjINT_EULER,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}
HYDRO_MAGIC = 7391.0                            # = _hydro.MAGIC; guards the process-global callback
#: the callback's parameters (custom numeric "auv_mj_hydro"); _hydro.c reads them in this order
HYDRO_NUMERIC = Layout("hydro_numeric", ("magic", "enable", "a_x", "a_y", "X_u", "X_uu", "Y_v", "Y_vv", "N_r",
                                         "N_rr", "body"))
_NPARAM = HYDRO_NUMERIC.size
#: the `VehicleParams` fields that `plant_fields` writes (and `name`, which no field carries): two
#: parameter sets equal in every other field give the same compiled model once their plant fields
#: are written, so they can share one compilation (`structure_key`)
PLANT_PARAMS = frozenset(("name", "mass", "inertia_z", "X_udot", "Y_vdot", "N_rdot", "X_u", "X_uu", "Y_v", "Y_vv",
                          "N_r", "N_rr"))


def build_spec(params: VehicleParams) -> mujoco.MjSpec:
    """The MjSpec of `params`' vehicle: the MJCF template with every number written from `params`."""
    spec = mujoco.MjSpec.from_file(str(assets.mjcf_path(MJCF_FILE)))
    hull = spec.body(HULL)
    hull.mass = params.mass
    hull.inertia = [0.2 * params.inertia_z, 0.8 * params.inertia_z, params.inertia_z]  # roll/pitch unused
    spec.joint("yaw").armature = -params.N_rdot
    geom = spec.geom(HULL)
    geom.size = list(params.semi_axes)
    spec.option.density = FLUID_DENSITY
    spec.option.viscosity = 0.0
    for name, side in zip(THRUSTERS, (+1.0, -1.0), strict=False):
        pos = [params.thruster_x, side * params.lever_arm, 0.0]
        spec.site(name).pos = pos
        spec.geom(name).pos = pos
        act = spec.actuator(name)
        act.ctrlrange = [params.thrust_min, params.thrust_max]
        if params.thruster_tau > 0:
            act.dyntype = mujoco.mjtDyn.mjDYN_FILTER
            act.dynprm = [params.thruster_tau] + [0.0] * 9
    spec.numeric(NUMERIC).data = _numeric_data(params, body_id=1)
    return spec


def build_model(params: VehicleParams, dt: float = DEFAULT_DT, integrator: str = "RK4") -> mujoco.MjModel:
    """Compile the vehicle's MjModel (a fresh copy of a cached compilation).

    Parameters
    ----------
    params : VehicleParams
    dt : float
        Physics time step [s].
    integrator : {"RK4", "euler", "implicitfast"}
        RK4 (default) keeps the callback's elimination 4th order; the others are 1st order here,
        because all hydrodynamic forces are explicit.
    """
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {sorted(INTEGRATORS)} (got {integrator!r})")
    return copy.copy(_compile(params, float(dt), integrator))


@functools.lru_cache(maxsize=64)
def _compile(params: VehicleParams, dt: float, integrator: str) -> mujoco.MjModel:
    spec = build_spec(params)
    spec.option.timestep = dt
    spec.option.integrator = INTEGRATORS[integrator]
    model = spec.compile()
    if tuple(model.joint(j).dofadr[0] for j in JOINTS) != (0, 1, 2) or model.nv != 3:
        raise RuntimeError("the hull joints must be the model's dofs 0, 1, 2 (see _hydro.c)")
    if model.body(HULL).id != 1 or model.numeric_adr[0] != 0 or model.nnumeric < 1:
        raise RuntimeError("unexpected model layout: hull must be body 1, hydro numeric the first field")
    write_model_fields(model, params)
    return model


def structure_key(params: VehicleParams, dt: float, integrator: str) -> tuple:
    """What a compiled model of `params` depends on besides its plant fields (`PLANT_PARAMS`):
    models with equal keys differ only in the entries `plant_fields` writes."""
    return (tuple((f.name, getattr(params, f.name)) for f in dataclasses.fields(params) if f.name not in PLANT_PARAMS),
            float(dt), integrator)


def _numeric_data(params: VehicleParams, body_id: int) -> list[float]:
    return list(HYDRO_NUMERIC.pack(magic=HYDRO_MAGIC, enable=1.0, a_x=-params.X_udot, a_y=-params.Y_vdot,
                                   X_u=params.X_u, X_uu=params.X_uu, Y_v=params.Y_v, Y_vv=params.Y_vv,
                                   N_r=params.N_r, N_rr=params.N_rr, body=float(body_id)))


def plant_fields(params: VehicleParams, model: mujoco.MjModel) -> dict[str, tuple[Any, Any]]:
    """Model fields that carry `params`' inertia and hydrodynamics: ``{field: (index, value)}``.

    The same entries are written into a freshly compiled model and into the per-simulation copies of
    a `mujoco.batch.Batch` (for parameter uncertainty), so the two can never disagree. Never call
    ``mj_setConst`` afterwards: it recomputes ``geom_fluid`` from the geometry.
    """
    body = model.body(HULL).id
    geom = model.geom(HULL).id
    rho = model.opt.density
    a_x, a_y, a_r = -params.X_udot, -params.Y_vdot, -params.N_rdot
    fluid = np.zeros(mujoco.mjNFLUID)
    fluid[0] = 1.0                                   # ellipsoid model on for this geom
    fluid[1:6] = 0.0                                 # blunt/slender/angular drag, Kutta, Magnus: off
    fluid[6:9] = np.array([a_x, a_y, a_y]) / rho     # virtual mass per unit density (heave unused)
    fluid[9:12] = np.array([0.0, 0.0, a_r]) / rho    # virtual inertia: (I_A w) x w = 0 in the plane
    return {
        "body_mass": (body, params.mass),
        "body_inertia": (body, np.array([0.2, 0.8, 1.0]) * params.inertia_z),
        "dof_armature": (2, a_r),
        # constants that mj_setConst derives from the fields above and that the dynamics read:
        # MuJoCo 4's "simple body" shortcut takes the diagonal mass matrix from dof_M0, and the
        # subtree mass enters the centre-of-mass computations. (invweight0 and acc0 only scale
        # constraints and muscles, which this model has none of.)
        "dof_M0": (slice(0, 3), np.array([params.mass, params.mass, params.inertia_z + a_r])),
        "body_subtreemass": (slice(0, 2), np.array([params.mass, params.mass])),
        "geom_fluid": (geom, fluid),
        "numeric_data": (slice(0, _NPARAM), np.array(_numeric_data(params, body))),
    }


def write_model_fields(model: mujoco.MjModel, params: VehicleParams) -> None:
    """Write `params`' plant fields into `model` (a model of the same `structure_key`)."""
    for name, (index, value) in plant_fields(params, model).items():
        getattr(model, name)[index] = value


def write_plant_fields(arrays: dict[str, np.ndarray], row, params: VehicleParams, model: mujoco.MjModel) -> None:
    """Write `params` into per-simulation arrays (``Batch.expand`` results) at simulation `row`."""
    for name, (index, value) in plant_fields(params, model).items():
        arrays[name][row][index] = value  # pyright: ignore[reportCallIssue, reportArgumentType]


def set_hydro_enabled(model: mujoco.MjModel, enabled: bool) -> None:
    """Switch the native hydrodynamics off (bare rigid body + fluid model) or on, for benchmarks."""
    model.numeric_data[HYDRO_NUMERIC.index.enable] = 1.0 if enabled else 0.0
