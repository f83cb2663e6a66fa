"""Disturbance statistics, seeding, and the paper's preset."""

import numpy as np
import pytest

from auv_mj.physics import plants
from auv_mj.loop.disturbances import DisturbanceConfig, Disturbances
from auv_mj.errors import ConfigError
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
