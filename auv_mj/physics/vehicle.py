"""Vehicle parameters as data: TOML files loaded into a frozen dataclass.

A vehicle file (``auv_mj/vehicles/<name>.toml``, or any path) holds every coefficient of the 3-DOF
model as a table ``{value = ..., unit = "...", source = "..."}``. The loader checks the layout
(unknown and missing keys), the units, and that each value is finite and physical; any problem is a
`ConfigError` whose one-line message names the file and the key.

Sign conventions (the paper's eqs. 4-6, docs/conventions.md):

- added-mass derivatives keep Fossen's sign, so they are <= 0 and m11 = m - X_udot > m;
- damping coefficients are positive: the surge force is -X_u u - X_uu u|u|.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from auv_mj.config import named_file, read_toml
from auv_mj.errors import ConfigError

__all__ = ["VehicleParams", "load_vehicle", "list_vehicles", "DEFAULT_VEHICLE", "VEHICLE_DIR"]

VEHICLE_DIR = Path(__file__).parent.parent / "vehicles"
DEFAULT_VEHICLE = "flatfish-185"

# (section, key) -> (field name, unit, check). check: "pos" > 0, "nonneg" >= 0, "nonpos" <= 0, "any".
_SCHEMA: dict[tuple[str, str], tuple[str, str, str]] = {
    ("rigid_body", "mass"): ("mass", "kg", "pos"),
    ("rigid_body", "inertia_z"): ("inertia_z", "kg m^2", "pos"),
    ("added_mass", "X_udot"): ("X_udot", "kg", "nonpos"),
    ("added_mass", "Y_vdot"): ("Y_vdot", "kg", "nonpos"),
    ("added_mass", "N_rdot"): ("N_rdot", "kg m^2", "nonpos"),
    ("damping", "X_u"): ("X_u", "kg/s", "nonneg"),
    ("damping", "X_uu"): ("X_uu", "kg/m", "nonneg"),
    ("damping", "Y_v"): ("Y_v", "kg/s", "nonneg"),
    ("damping", "Y_vv"): ("Y_vv", "kg/m", "nonneg"),
    ("damping", "N_r"): ("N_r", "kg m^2/s", "nonneg"),
    ("damping", "N_rr"): ("N_rr", "kg m^2", "nonneg"),
    ("thrusters", "lever_arm"): ("lever_arm", "m", "pos"),
    ("thrusters", "x_position"): ("thruster_x", "m", "any"),
    ("thrusters", "thrust_min"): ("thrust_min", "N", "any"),
    ("thrusters", "thrust_max"): ("thrust_max", "N", "pos"),
    ("thrusters", "time_constant"): ("thruster_tau", "s", "nonneg"),
    ("hull", "semi_axes"): ("semi_axes", "m", "pos"),
}
_TOP_LEVEL = {"name", "description"}
_CHECK_TEXT = {"pos": "> 0", "nonneg": ">= 0", "nonpos": "<= 0 (Fossen sign: added mass is -X_udot)"}


@dataclass(frozen=True)
class VehicleParams:
    """Parameters of the 3-DOF flat-fish model (SI units, body frame x fwd / y port / z up).

    Attributes
    ----------
    name, description : str
    mass : float
        Rigid-body mass m [kg].
    inertia_z : float
        Rigid-body yaw inertia I_z about the centre of mass [kg m^2].
    X_udot, Y_vdot, N_rdot : float
        Added-mass derivatives (Fossen sign, <= 0) [kg, kg, kg m^2].
    X_u, Y_v, N_r : float
        Linear damping, positive [kg/s, kg/s, kg m^2/s].
    X_uu, Y_vv, N_rr : float
        Quadratic damping X_u|u|, Y_v|v|, N_r|r|, positive [kg/m, kg/m, kg m^2].
    lever_arm : float
        b, half the spacing of the two stern thrusters: they sit at body y = +b (port) and -b [m].
    thruster_x : float
        Body x of the thrusters [m] (no effect on the dynamics: the thrust is along body x).
    thrust_min, thrust_max : float
        Per-thruster thrust limits [N] (the saturation).
    thruster_tau : float
        First-order thruster lag time constant [s]; 0 = ideal thruster.
    semi_axes : tuple of float
        Hull ellipsoid semi-axes (x, y, z) [m], for the visual and the fluid geom.
    source : str
        The file the parameters were read from.
    """

    name: str
    description: str
    mass: float
    inertia_z: float
    X_udot: float
    Y_vdot: float
    N_rdot: float
    X_u: float
    X_uu: float
    Y_v: float
    Y_vv: float
    N_r: float
    N_rr: float
    lever_arm: float
    thruster_x: float
    thrust_min: float
    thrust_max: float
    thruster_tau: float
    semi_axes: tuple[float, float, float]
    source: str = "<built in code>"

    # -- derived quantities (paper notation) --------------------------------------------------
    @property
    def m11(self) -> float:
        """Surge inertia m - X_udot [kg]."""
        return self.mass - self.X_udot

    @property
    def m22(self) -> float:
        """Sway inertia m - Y_vdot [kg]."""
        return self.mass - self.Y_vdot

    @property
    def m33(self) -> float:
        """Yaw inertia I_z - N_rdot [kg m^2]."""
        return self.inertia_z - self.N_rdot

    @property
    def max_surge_force(self) -> float:
        """F_u with both thrusters at their upper limit [N]."""
        return 2.0 * self.thrust_max

    def steady_surge_speed(self, surge_force: float) -> float:
        """Steady speed u > 0 solving X_u u + X_uu u|u| = F_u, for F_u >= 0 [m/s]."""
        if surge_force <= 0:
            return 0.0
        if self.X_uu == 0:
            return surge_force / self.X_u
        return (-self.X_u + math.sqrt(self.X_u**2 + 4 * self.X_uu * surge_force)) / (2 * self.X_uu)

    def scaled(self, factor: float) -> VehicleParams:
        """Every inertia and damping coefficient multiplied by `factor` (parameter uncertainty).

        The paper's "+20 %" study is ``scaled(1.2)``: m, I_z, the added-mass derivatives (so m11,
        m22, m33) and all six damping coefficients. Thruster data are unchanged.
        """
        names = ("mass", "inertia_z", "X_udot", "Y_vdot", "N_rdot", "X_u", "X_uu", "Y_v", "Y_vv", "N_r", "N_rr")
        return dataclasses.replace(
            self,
            name=f"{self.name}*{factor:g}",
            **{n: getattr(self, n) * factor for n in names},
        )


def _unit(text: str) -> str:
    return " ".join(str(text).replace("·", " ").split())


def _read_entry(raw, source: str, key: str, unit: str, check: str):
    if not isinstance(raw, dict):
        raise ConfigError("expected a table {value = ..., unit = ..., source = ...}", source=source, key=key)
    extra = set(raw) - {"value", "unit", "source"}
    if extra:
        raise ConfigError(f"unknown keys {sorted(extra)} (allowed: value, unit, source)", source=source, key=key)
    for k in ("value", "unit", "source"):
        if k not in raw:
            raise ConfigError(f"missing '{k}'", source=source, key=key)
    if _unit(raw["unit"]) != unit:
        raise ConfigError(f"unit must be '{unit}' (got '{raw['unit']}')", source=source, key=key)
    value = raw["value"]
    values = value if isinstance(value, list) else [value]
    if key == "hull.semi_axes" and (not isinstance(value, list) or len(value) != 3):
        raise ConfigError("value must be a list of 3 numbers", source=source, key=key)
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ConfigError(f"value must be a number (got {v!r})", source=source, key=key)
        if not math.isfinite(v):
            raise ConfigError(f"value must be finite (got {v})", source=source, key=key)
        if (check == "pos" and v <= 0) or (check == "nonneg" and v < 0) or (check == "nonpos" and v > 0):
            raise ConfigError(f"value must be {_CHECK_TEXT[check]} (got {v})", source=source, key=key)
    return tuple(float(v) for v in value) if isinstance(value, list) else float(value)


def _validate(p: VehicleParams, source: str) -> None:
    """Cross-field checks (single-field ranges are checked while reading)."""
    for name, value, key in (("m11", p.m11, "added_mass.X_udot"), ("m22", p.m22, "added_mass.Y_vdot"),
                             ("m33", p.m33, "added_mass.N_rdot")):
        if not value > 0:
            raise ConfigError(f"{name} must be > 0 (got {value})", source=source, key=key)
    if not p.thrust_min < p.thrust_max:
        raise ConfigError(f"thrust_min must be < thrust_max ({p.thrust_min} >= {p.thrust_max})",
                          source=source, key="thrusters.thrust_min")
    if p.X_u == 0 and p.X_uu == 0:
        raise ConfigError("surge damping X_u and X_uu cannot both be 0 (no steady speed)", source=source,
                          key="damping.X_u")


def _from_mapping(data: dict, source: str) -> VehicleParams:
    unknown = set(data) - _TOP_LEVEL - {s for s, _ in _SCHEMA}
    if unknown:
        raise ConfigError(f"unknown keys {sorted(unknown)}", source=source)
    for key in _TOP_LEVEL:
        if key not in data:
            raise ConfigError("missing key", source=source, key=key)
        if not isinstance(data[key], str):
            raise ConfigError("must be a string", source=source, key=key)
    fields: dict[str, Any] = {"name": data["name"], "description": data["description"], "source": source}
    sections = {s for s, _ in _SCHEMA}
    for section in sections:
        table = data.get(section)
        if not isinstance(table, dict):
            raise ConfigError("missing section" if table is None else "must be a table", source=source, key=section)
        allowed = {k for s, k in _SCHEMA if s == section}
        extra = set(table) - allowed
        if extra:
            raise ConfigError(f"unknown keys {sorted(extra)} (allowed: {', '.join(sorted(allowed))})",
                              source=source, key=section)
    for (section, key), (field, unit, check) in _SCHEMA.items():
        if key not in data[section]:
            raise ConfigError("missing key", source=source, key=f"{section}.{key}")
        fields[field] = _read_entry(data[section][key], source, f"{section}.{key}", unit, check)
    params = VehicleParams(**fields)
    _validate(params, source)
    return params


def list_vehicles() -> list[str]:
    """Names of the built-in vehicle files."""
    return sorted(p.stem for p in VEHICLE_DIR.glob("*.toml"))


#: vehicles parsed so far, by (path, file contents): a worker builds many batches of one vehicle,
#: and parsing its TOML costs ~2 ms (VehicleParams is frozen, so sharing it is safe)
_LOADED: dict[tuple, VehicleParams] = {}


def load_vehicle(name_or_path: str | Path = DEFAULT_VEHICLE) -> VehicleParams:
    """Load a vehicle by built-in name (see `list_vehicles`) or by path to a ``.toml`` file.

    Raises
    ------
    ConfigError
        Unknown name, unreadable file, TOML syntax error, or a bad key or value.
    """
    path, _ = named_file(name_or_path, VEHICLE_DIR, "vehicle", "vehicle")
    try:
        key = (str(path), Path(path).read_bytes())
    except OSError:
        key = None   # read_toml names the problem
    hit = _LOADED.get(key) if key is not None else None
    if hit is None:
        hit = _from_mapping(read_toml(path), str(path))
        if key is not None:
            _LOADED[key] = hit
    return hit
