"""Random paths (`auv_mj.guidance.random_path`, docs/model.md §2.6): drawn per seed, bounded
curvature, exact length, within the vehicle's turning ability."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from auv_mj.errors import ConfigError
from auv_mj.guidance import paths, random_path
from auv_mj.loop.scenario import batch_key, load_scenario
from auv_mj.physics.maneuvers import steady_turning_radius
from auv_mj.physics.vehicle import load_vehicle


def _kappa(path, ds=0.05):
    s = np.concatenate([np.arange(0.0, path.length, ds), path.knots])
    return path.at_arc_length(s).kappa


def test_same_seed_same_path_other_seed_other_path():
    a = paths.make_path("random", seed=7, length=250.0)
    b = paths.make_path("random", seed=7, length=250.0)
    c = paths.make_path("random", seed=8, length=250.0)
    s = np.linspace(0.0, 250.0, 501)
    pa, pb, pc = a.at_arc_length(s), b.at_arc_length(s), c.at_arc_length(s)
    assert np.array_equal(pa.x, pb.x) and np.array_equal(pa.y, pb.y) and np.array_equal(pa.kappa, pb.kappa)
    assert np.max(np.hypot(pa.x - pc.x, pa.y - pc.y)) > 1.0


@pytest.mark.parametrize("seed", range(20))
def test_curvature_never_exceeds_the_bound_and_length_matches(seed):
    length = 100.0 + 37.3 * seed
    p = paths.make_path("random", seed=seed, length=length, min_radius=12.0, segment=10.0 + seed)
    assert p.length == pytest.approx(length, rel=1e-12)
    k = _kappa(p)
    assert np.max(np.abs(k)) <= 1.0 / 12.0 * (1 + 1e-12)
    assert np.max(np.abs(k)) > 0.2 / 12.0          # it does turn (20 uniform draws: P(all < 0.2 k_max) ~ 1e-14)
    # curvature is continuous across the knots (G2), zero at both ends
    inner = p.knots[1:-1]
    left, right = p.at_arc_length(inner - 1e-9).kappa, p.at_arc_length(inner + 1e-9).kappa
    assert np.max(np.abs(left - right)) < 1e-6 / 12.0
    assert p.at_arc_length(0.0).kappa == 0.0 and p.at_arc_length(length).kappa == pytest.approx(0.0, abs=1e-15)


def test_geometry_is_consistent_arc_length_and_curvature():
    """Positions integrate the tangent (|dp/ds| = 1) and the tangent angle integrates the curvature."""
    p = paths.make_path("random", seed=3, length=300.0)
    s = np.linspace(0.0, 300.0, 30001)
    pt = p.at_arc_length(s)
    step = np.hypot(np.diff(pt.x), np.diff(pt.y))
    assert np.allclose(step, 0.01, rtol=1e-6)
    dpsi = np.diff(np.asarray(pt.psi))
    k_mid = 0.5 * (pt.kappa[1:] + pt.kappa[:-1])
    assert np.max(np.abs(dpsi - k_mid * 0.01)) < 1e-8


def test_scenario_draws_the_path_from_its_seed_and_the_bound_from_the_vehicle():
    s = load_scenario("random")
    r_turn = steady_turning_radius(load_vehicle(s.vehicle), s.guidance.speed)
    path0 = s.make_path()
    assert path0.min_radius == pytest.approx(random_path.RADIUS_MARGIN * r_turn)
    assert np.max(np.abs(_kappa(path0))) <= 1.0 / (random_path.RADIUS_MARGIN * r_turn) * (1 + 1e-12)
    s5 = replace(s, seed=5)
    assert s5.make_path().seed == 5 and path0.seed == s.seed
    assert batch_key(s5) != batch_key(s)         # different paths never share a batch
    fixed = load_scenario("random", ["path.seed=11", "path.min_radius=30.0"])
    assert replace(fixed, seed=5).make_path().seed == 11
    assert replace(fixed, seed=5).make_path().min_radius == 30.0


def test_bad_values_are_config_errors():
    for kw, key in (({"length": -1.0}, "length"), ({"segment": 0.0}, "segment"), ({"min_radius": 0.0}, "min_radius"),
                    ({"seed": 1.5}, "seed"), ({"length": 1e5, "segment": 1.0}, "segment")):
        with pytest.raises(ConfigError) as exc:
            paths.make_path("random", **kw)
        assert exc.value.key == key
    with pytest.raises(ConfigError) as exc:
        load_scenario("random", ["path.min_radius=1.0"])
    assert exc.value.key == "path.min_radius" and "turning radius" in exc.value.reason
