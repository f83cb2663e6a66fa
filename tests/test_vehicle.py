"""Vehicle parameter files: the default set, and rejection of bad files with one-line errors."""

import math
import re

import pytest

from auv_mj.errors import ConfigError
from auv_mj.physics.vehicle import VEHICLE_DIR, list_vehicles, load_vehicle

DEFAULT = (VEHICLE_DIR / "flatfish-185.toml").read_text()


def test_default_vehicle_is_the_185kg_flatfish_set():
    p = load_vehicle()
    assert (p.mass, p.inertia_z) == (185.0, 50.0)
    assert (p.m11, p.m22, p.m33) == (215.0, 265.0, 80.0)  # docs/model.md §1.2
    assert (p.X_u, p.X_uu, p.Y_v, p.Y_vv, p.N_r, p.N_rr) == (70, 100, 100, 200, 50, 100)
    assert (p.lever_arm, p.thrust_min, p.thrust_max) == (0.3, -150.0, 150.0)


def test_steady_speed_is_the_positive_root():
    p = load_vehicle()
    u = p.steady_surge_speed(170.0)
    assert u == pytest.approx(1.0, abs=1e-12)  # 70 u + 100 u^2 = 170  ->  u = 1
    assert p.X_u * u + p.X_uu * u * abs(u) == pytest.approx(170.0)


def test_second_vehicle_by_name_and_by_path(tmp_path):
    assert {"flatfish-185", "heavy-hull"} <= set(list_vehicles())
    heavy = load_vehicle("heavy-hull")
    assert heavy.mass > 2000 and heavy.thruster_tau > 0
    f = tmp_path / "mine.toml"
    f.write_text(DEFAULT.replace('name = "flatfish-185"', 'name = "mine"'))
    assert load_vehicle(f).name == "mine"
    assert load_vehicle(str(f)).source == str(f)


def _bad(tmp_path, text):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_vehicle(f)
    msg = str(info.value)
    assert "\n" not in msg and str(f) in msg
    return msg


@pytest.mark.parametrize(
    "old, new, fragment",
    [
        ("mass = { value = 185.0,", "mass = { value = -185.0,", r"rigid_body\.mass: value must be > 0"),
        ("X_udot = { value = -30.0,", "X_udot = { value = 30.0,", r"added_mass\.X_udot: value must be <= 0"),
        ("inertia_z = { value = 50.0,", "inertia_z = { value = 0.0,", r"rigid_body\.inertia_z: value must be > 0"),
        ("X_u = { value = 70.0,", "X_u = { value = -70.0,", r"damping\.X_u: value must be >= 0"),
        ("N_rr = { value = 100.0,", "N_rr = { value = nan,", r"damping\.N_rr: value must be finite"),
        ("N_r = { value = 50.0,", "N_r = { value = inf,", r"damping\.N_r: value must be finite"),
        ("thrust_min = { value = -150.0,", "thrust_min = { value = 200.0,", r"thrust_min must be < thrust_max"),
        ('X_u = { value = 70.0, unit = "kg/s"', 'X_u = { value = 70.0, unit = "g/s"', r"unit must be 'kg/s'"),
        ("X_u = { value = 70.0,", 'X_u = { value = "fast",', r"value must be a number"),
        ("lever_arm = { value = 0.3,", "lever_arm = { value = 0.0,", r"thrusters\.lever_arm: value must be > 0"),
        ("[damping]", "[damping]\nX_vv = { value = 1.0, unit = \"kg/m\", source = \"x\" }",
         r"damping: unknown keys \['X_vv'\]"),
        ("[hull]", "[hulls]", r"unknown keys \['hulls'\]"),
    ],
)
def test_bad_values_are_rejected_with_file_and_key(tmp_path, old, new, fragment):
    assert old in DEFAULT
    msg = _bad(tmp_path, DEFAULT.replace(old, new, 1))
    assert re.search(fragment, msg), msg


def test_missing_key_and_syntax_error(tmp_path):
    text = "\n".join(line for line in DEFAULT.splitlines() if not line.startswith("Y_vv"))
    assert "damping.Y_vv: missing key" in _bad(tmp_path, text)
    assert "TOML syntax error" in _bad(tmp_path, DEFAULT + "\n[[[")
    assert "missing 'source'" in _bad(tmp_path, DEFAULT.replace(', source = "same files; linear yaw damping"', ""))


def test_unknown_name_and_missing_file():
    with pytest.raises(ConfigError, match="unknown vehicle 'nope'"):
        load_vehicle("nope")
    with pytest.raises(ConfigError, match="file not found"):
        load_vehicle("/no/such/vehicle.toml")


def test_scaled_parameters_for_uncertainty():
    p = load_vehicle().scaled(1.2)
    assert p.m11 == pytest.approx(1.2 * 215) and p.N_rr == pytest.approx(120)
    assert p.thrust_max == 150.0 and math.isclose(p.lever_arm, 0.3)
