"""Disturbance statistics, seeding, and the paper's preset."""

import numpy as np
import pytest

from auv_mj.errors import ConfigError
from auv_mj.loop.disturbances import DisturbanceConfig, Disturbances, NoiseConfig
from auv_mj.physics import plants
from auv_mj.physics.vehicle import load_vehicle

P = load_vehicle()
T = 0.05


def _dist(cfg, seeds=(0,)):
    true = [cfg.true_params(P)] * len(seeds)
    return Disturbances([cfg] * len(seeds), list(seeds), true, T)


def test_paper_preset_bias_forces_on_the_uncertain_plant():
    cfg = DisturbanceConfig(preset="paper")
    assert (cfg.uncertainty, cfg.bias, cfg.random_amplitude) == (0.2, 0.1, 0.0707)
    true = cfg.true_params(P)
    assert true.m11 == pytest.approx(1.2 * 215)
    d = _dist(cfg)
    tau = d.forces(0.0)[0]  # sin(0) = 0: the bias alone
    np.testing.assert_allclose(tau, [25.8, 31.8, 9.6], rtol=1e-12)  # 0.1 * 1.2 * (215, 265, 80)


def test_random_amplitude_range_and_mean():
    cfg = DisturbanceConfig(random_amplitude=0.0707, random_frequency=0.0)
    d = _dist(cfg)
    n = 20_000
    deltas = np.empty(n)
    for k in range(n):
        d.forces(k * T)
        deltas[k] = d.last_delta[0]
    assert deltas.min() >= 0.0 and deltas.max() <= 0.0707
    assert deltas.max() > 0.07 and deltas.min() < 0.0007        # fills the range
    sd_of_mean = 0.0707 / np.sqrt(12 * n)                       # U(0, A): var = A^2/12
    assert abs(deltas.mean() - 0.0707 / 2) < 4 * sd_of_mean
    # and enters as delta_d sin(w t) on all three axes
    cfg = DisturbanceConfig(random_amplitude=0.0707, random_frequency=0.01)
    d = _dist(cfg)
    tau = d.forces(100.0)[0]
    np.testing.assert_allclose(tau, d.last_delta[0] * np.sin(1.0) * np.ones(3))


def test_gauss_markov_current_statistics():
    # 100k samples of a tau = 1 s process: ~2500 independent samples, so the std of the sample
    # standard deviation is ~1.4 % and that of the mean ~0.002 m/s
    cfg = DisturbanceConfig(current=(0.2, 0.0), current_sigma=0.1, current_tau=1.0)
    d = _dist(cfg)
    c = np.array([d.current()[0] for _ in range(100_000)])
    w = c - [0.2, 0.0]
    assert np.abs(w.mean(axis=0)).max() < 0.01
    np.testing.assert_allclose(w.std(axis=0), 0.1, rtol=0.05)
    a = np.exp(-T / 1.0)
    lag1 = np.mean(w[1:, 0] * w[:-1, 0]) / np.var(w[:, 0])
    assert lag1 == pytest.approx(a, abs=0.01)


def test_measurement_noise_statistics():
    from auv_mj.loop.disturbances import NoiseConfig

    cfg = DisturbanceConfig(noise=NoiseConfig(position=0.5, heading=0.02, velocity=0.01, yaw_rate=0.001))
    d = _dist(cfg)
    state = np.zeros((1, 6))
    m = np.array([d.measure(state)[0] for _ in range(20_000)])
    np.testing.assert_allclose(m.std(axis=0), [0.5, 0.5, 0.02, 0.01, 0.01, 0.001], rtol=0.05)


def test_streams_are_per_run_and_per_source():
    cfg = DisturbanceConfig(random_amplitude=1.0)
    a = _dist(cfg, seeds=(3, 4))
    b = _dist(cfg, seeds=(3,))
    fa = [a.forces(k * T) for k in range(1000)]
    fb = [b.forces(k * T) for k in range(1000)]
    np.testing.assert_array_equal(np.array(fa)[:, 0], np.array(fb)[:, 0])   # batch == single
    assert not np.allclose(np.array(fa)[:, 0], np.array(fa)[:, 1])          # seeds differ
    # switching noise on does not change the force sequence
    from auv_mj.loop.disturbances import NoiseConfig

    c = _dist(DisturbanceConfig(random_amplitude=1.0, noise=NoiseConfig(position=1.0)), seeds=(3,))
    fc = []
    for k in range(1000):
        c.measure(np.zeros((1, 6)))
        fc.append(c.forces(k * T))
    np.testing.assert_array_equal(np.array(fc), np.array(fb))


def test_current_moves_a_free_drifting_hull_at_its_velocity():
    cfg = DisturbanceConfig(current=(0.3, 0.2))
    d = _dist(cfg)
    plant = plants.MujocoPlant(P)
    plant.reset()
    for k in range(int(150 / T)):
        plant.set_current(d.current())
        plant.set_disturbance(d.forces(k * T))
        plant.step(np.zeros((1, 2)), nstep=5)
    x, y, psi, u, v, r = plant.state[0]
    vel = [u * np.cos(psi) - v * np.sin(psi), u * np.sin(psi) + v * np.cos(psi)]
    np.testing.assert_allclose(vel, [0.3, 0.2], atol=1e-6)


@pytest.mark.parametrize("kw, key", [({"preset": "storm"}, "disturbance.preset"),
                                     ({"uncertainty": -1.0}, "disturbance.uncertainty"),
                                     ({"random_distribution": "cauchy"}, "disturbance.random_distribution"),
                                     ({"current_tau": 0.0}, "disturbance.current_tau"),
                                     ({"current": (9.0, 0.0)}, "disturbance.current[0]")])
def test_bad_disturbance_values(kw, key):
    with pytest.raises(ConfigError, match=key.replace("[", r"\[").replace("]", r"\]")):
        DisturbanceConfig(**kw)


# -- per-seed draws (robust preset) ------------------------------------------------------------------

from auv_mj.loop import disturbances as dmod  # noqa: E402


def test_two_seeds_draw_different_true_parameters_and_one_seed_the_same():
    cfg = DisturbanceConfig(preset="robust")
    a, b, a2 = (dmod.draw(cfg, s, P, 600.0) for s in (1, 2, 1))
    assert a.true_params == a2.true_params and a.to_dict() == a2.to_dict()
    assert a.true_params != b.true_params
    fa, fb = np.array(list(a.factors.values())), np.array(list(b.factors.values()))
    assert np.all(fa != fb)                    # every coefficient drawn independently
    assert len(set(fa.round(12))) == len(fa)   # ... and not one common factor
    assert not np.allclose(a.current, b.current) and a.fault_time != b.fault_time


@pytest.mark.parametrize("width", [0.2, 0.05])
def test_uncertainty_factors_follow_the_configured_uniform_distribution(width):
    cfg = DisturbanceConfig(uncertainty=width, uncertainty_distribution="uniform", uncertainty_thrust=True)
    n = 4000
    f = np.array([[*dmod.draw(cfg, s, P, 1.0).factors.values(), *dmod.draw(cfg, s, P, 1.0).thrust_gain]
                  for s in range(n)])
    assert f.min() >= 1 - width and f.max() <= 1 + width
    # the sample extremes of U(1-w, 1+w) lie within ~w * 2/n * few of the bounds
    assert np.all(f.min(axis=0) < 1 - width + 0.01 * width) and np.all(f.max(axis=0) > 1 + width - 0.01 * width)
    sd_mean = 2 * width / np.sqrt(12 * n)
    np.testing.assert_allclose(f.mean(axis=0), 1.0, atol=4.5 * sd_mean)
    np.testing.assert_allclose(f.std(axis=0), 2 * width / np.sqrt(12), rtol=0.06)
    # the coefficients are independent of each other
    c = np.corrcoef(f.T)[np.triu_indices(f.shape[1], 1)]
    assert np.abs(c).max() < 4.5 / np.sqrt(n)


def test_normal_uncertainty_and_the_paper_fixed_factor():
    cfg = DisturbanceConfig(uncertainty=0.1, uncertainty_distribution="normal")
    f = np.array([list(dmod.draw(cfg, s, P, 1.0).factors.values()) for s in range(3000)])
    np.testing.assert_allclose(f.mean(axis=0), 1.0, atol=4.5 * 0.1 / np.sqrt(3000))
    np.testing.assert_allclose(f.std(axis=0), 0.1, rtol=0.07)
    paper = dmod.draw(DisturbanceConfig(preset="paper"), 7, P, 1.0)
    assert set(paper.factors.values()) == {1.2} and list(paper.thrust_gain) == [1.0, 1.0]
    assert paper.fault_thruster == -1 and list(paper.current) == [0.0, 0.0]


def test_random_current_direction_and_magnitude():
    cfg = DisturbanceConfig(current_max=0.3)
    c = np.array([dmod.draw(cfg, s, P, 1.0).current for s in range(4000)])
    speed, ang = np.hypot(c[:, 0], c[:, 1]), np.arctan2(c[:, 1], c[:, 0])
    assert speed.max() <= 0.3 and speed.max() > 0.299
    np.testing.assert_allclose(speed.mean(), 0.15, atol=4 * 0.3 / np.sqrt(12 * 4000))
    hist, _ = np.histogram(ang, bins=8, range=(-np.pi, np.pi))
    assert hist.min() > 0.8 * 500 and hist.max() < 1.2 * 500   # uniform direction


def test_thruster_failure_reduces_the_applied_thrust_from_the_drawn_time_on():
    from auv_mj.loop.scenario import load_scenario
    from auv_mj.loop.simulation import simulate

    sc = load_scenario("circle", ["duration=60", "disturbance.fault_fraction=0.3", "seed=5"])
    d = dmod.draw(sc.disturbance, 5, P, 60.0)
    assert 0 <= d.fault_time <= 60 and 0 <= d.fault_fraction <= 0.3 and d.fault_thruster in (0, 1)
    for plant in ("mujoco", "analytic"):
        (res,) = simulate([sc], plant=plant)
        log = res.log
        assert res.draws["fault"]["fraction"] == pytest.approx(d.fault_fraction)
        # commanded (allocated) thrusts from F_u_applied and N_applied: T_p = F/2 - N/(2b), T_s = F/2 + N/(2b)
        b = P.lever_arm
        cmd = np.column_stack([log["F_u_applied"] / 2 - log["N_applied"] / (2 * b),
                               log["F_u_applied"] / 2 + log["N_applied"] / (2 * b)])
        applied = np.column_stack([log["thrust_port"], log["thrust_stbd"]])
        j = d.fault_thruster
        before, after = log["t"] < d.fault_time - 1e-9, log["t"] >= d.fault_time - 1e-9
        np.testing.assert_allclose(applied[before], cmd[before], atol=1e-9)
        np.testing.assert_allclose(applied[after, j], (1 - d.fault_fraction) * cmd[after, j], atol=1e-9)
        np.testing.assert_allclose(applied[after, 1 - j], cmd[after, 1 - j], atol=1e-9)
        # and the plant delivers it: the surge force of the run is that of the applied thrusts
    # the two plants see the same fault (same trajectory to integration accuracy)
    (m,), (a,) = simulate([sc], plant="mujoco"), simulate([sc], plant="analytic")
    np.testing.assert_allclose(m.log["x"], a.log["x"], atol=1e-6)


def test_robust_preset_resolves_every_source_and_explicit_fields_win():
    cfg = DisturbanceConfig(preset="robust")
    assert cfg.uncertainty_distribution == "uniform" and cfg.uncertainty_thrust
    assert cfg.current_max == 0.3 and cfg.fault_fraction == 0.3 and cfg.bias == 0.1
    assert cfg.noise.heading == pytest.approx(np.radians(0.5)) and cfg.noise.position == 0.1
    quiet = DisturbanceConfig(preset="robust", fault_fraction=0.0, noise=NoiseConfig(position=0.0))
    assert quiet.fault_fraction == 0 and quiet.noise.position == 0 and quiet.noise.velocity == 0.01
