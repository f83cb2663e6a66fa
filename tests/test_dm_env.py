"""The dm_control environment: specs, conformance, determinism, same physics as the plant, the
reward's incentives (forward progress only), episode ends, domain randomisation."""

import math

import numpy as np
import pytest

pytest.importorskip("dm_control", reason="dm-control is not installed (no labmaze wheel for this Python)")

from absl.testing import absltest
from dm_env import StepType, test_utils

from auv_mj.envs import dmc as dm_env
from auv_mj.envs.randomization import NOMINAL, UNCERTAIN, Randomization
from auv_mj.envs.scripted_policies import AutopilotPolicy
from auv_mj.envs.task import FAILED, FINISHED, TaskConfig
from auv_mj.guidance import paths
from auv_mj.physics import plants
from auv_mj.physics.vehicle import load_vehicle


def test_specs_are_bounded_and_normalised():
    env = dm_env.load("circle", random=0)
    a = env.action_spec()
    np.testing.assert_array_equal(a.minimum, [-1.0, -1.0])
    np.testing.assert_array_equal(a.maximum, [1.0, 1.0])
    spec = env.observation_spec()
    assert {k: v.shape for k, v in spec.items()} == {
        "path_errors": (2,), "heading_error": (2,), "velocity": (3,), "curvature": (1,), "speed_error": (1,)}
    for s in spec.values():
        assert np.all(np.isfinite(s.minimum)) and np.all(np.isfinite(s.maximum)) and np.all(s.minimum < s.maximum)
    ts = env.reset()
    assert abs(ts.observation["path_errors"][1]) <= TaskConfig().init_offset
    assert ts.observation["curvature"][0] == pytest.approx(1 / 50.0, rel=1e-6)
    # every observation of an episode lies within the spec, also while the vehicle spins (clipped)
    while not ts.last():
        ts = env.step([1.0, -1.0])
        for k, s in spec.items():
            s.validate(ts.observation[k])


class ConformanceTest(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """dm_env's own conformance tests, over episode ends (a 2 s time limit)."""

    def make_object_under_test(self):
        return dm_env.load("paper-ellipse", random=0, time_limit=2.0)

    def make_action_sequence(self):
        for k in range(100):
            yield np.array([1.0, 0.5 + 0.5 * math.sin(k)])


def test_same_seed_same_episode():
    def episode(seed):
        env = dm_env.load("paper-ellipse", random=seed, time_limit=5.0)
        ts, out = env.reset(), []
        while not ts.last():
            ts = env.step([0.66, 0.53])
            out.append(np.concatenate([ts.observation["path_errors"], [ts.reward]]))
        return np.array(out), env.task.params

    (a, pa), (b, pb) = episode(3), episode(3)
    np.testing.assert_array_equal(a, b)
    assert pa == pb
    c, pc = episode(4)
    assert not np.array_equal(a, c) and pc != pa


def test_actions_map_to_the_thrust_limits_and_step_the_auv_mj_plant():
    env = dm_env.load("circle", random=1, time_limit=10.0, randomization=NOMINAL)
    env.reset()
    start = env.physics.body_state()
    plant = plants.MujocoPlant(load_vehicle())
    plant.reset(start)
    for _ in range(100):
        env.step([0.8, 0.4])              # 150 N limits: 120 N and 60 N
        plant.step(np.array([[120.0, 60.0]]), nstep=5)
    np.testing.assert_allclose(env.physics.body_state(), plant.state[0], rtol=0, atol=1e-10)
    np.testing.assert_allclose(env.physics.thrust(), [120.0, 60.0])
    env.step([-1.0, 1.0])
    np.testing.assert_allclose(env.physics.thrust(), [-150.0, 150.0])


def test_each_episode_draws_its_vehicle_into_the_model():
    r = Randomization(uncertainty=0.2, current=0.3)
    env = dm_env.load("circle", random=5, randomization=r)
    nominal = load_vehicle()
    masses, drawn = [], []
    for _ in range(30):
        env.reset()
        p = env.task.params
        for k in UNCERTAIN:
            ratio = getattr(p, k) / getattr(nominal, k)
            assert 0.8 - 1e-12 <= ratio <= 1.2 + 1e-12
        assert np.hypot(*env.task.current) <= 0.3
        np.testing.assert_allclose(env.physics.model.body_mass[1], p.mass)
        np.testing.assert_allclose(env.physics.model.opt.wind[:2], env.task.current)
        masses.append(p.mass)
        drawn.append(p.X_u / nominal.X_u)
    assert len(set(masses)) == 30
    # independent factors: mass and X_u factors uncorrelated (|rho| < 3/sqrt(n) ~ 0.55)
    assert abs(np.corrcoef(np.array(masses) / nominal.mass, drawn)[0, 1]) < 0.55


def _run(env, policy, autopilot=False):
    ts, total, states = env.reset(), 0.0, []
    if autopilot:
        policy.reset()
    while not ts.last():
        action = policy(env.physics.body_state()) if autopilot else policy(ts.observation)
        ts = env.step(action)
        total += ts.reward
        states.append(env.physics.body_state())
    return total, ts, np.array(states)


def _backward(obs):
    """Follow the path in reverse: a PD steering towards psi_F + pi (+ an approach angle)."""
    y1 = obs["path_errors"][1]
    dpsi = math.atan2(obs["heading_error"][0], obs["heading_error"][1])   # psi - psi_F
    e = math.remainder(dpsi - math.pi - 0.8 * math.tanh(0.2 * y1), 2 * math.pi)
    N = -200.0 * e - 260.0 * (obs["velocity"][2] + obs["curvature"][0])
    common = 85.0 - 100.0 * obs["speed_error"][0]
    return np.clip([(common - N / 0.6) / 150.0, (common + N / 0.6) / 150.0], -1.0, 1.0)


def test_backwards_earns_less_than_forward_pd_and_pd_more_than_random():
    """The issue's finding: following the circle backwards earned reward 1 every step."""
    make = lambda seed: dm_env.load("circle", random=seed, time_limit=60.0)  # noqa: E731
    pd_return, _, pd_states = _run(make(2), AutopilotPolicy(make(2).task.task, "pd"), autopilot=True)
    env = make(2)
    back_return, _, states = _run(env, _backward)
    # the backward policy really follows the circle backwards: it stays near the path and goes round
    # the centre (0, 50) clockwise (~ -60 s x 1 m/s / 50 m) while the forward PD goes counter-clockwise
    assert np.all(np.abs(np.hypot(states[:, 0], states[:, 1] - 50.0) - 50.0) < 6.0)
    polar = lambda s: np.unwrap(np.arctan2(s[:, 1] - 50.0, s[:, 0]))  # noqa: E731
    assert polar(states)[-1] - polar(states)[0] < -0.6 and polar(pd_states)[-1] - polar(pd_states)[0] > 0.9
    rng = np.random.default_rng(0)
    random_return, _, _ = _run(make(2), lambda obs: rng.uniform(-1.0, 1.0, 2))
    steps = 60.0 / 0.05
    # on the path at the design speed a step earns ~1; backwards and random earn (almost) nothing
    assert pd_return > 0.9 * steps
    assert back_return < 0.05 * pd_return
    assert random_return < 0.1 * pd_return


def test_leaving_the_corridor_fails_with_discount_zero():
    env = dm_env.load("circle", random=0, time_limit=120.0)
    ts, n = env.reset(), 0
    while not ts.last():
        ts = env.step([1.0, 1.0])   # straight ahead: the circle curves away (R = 50 m)
        n += 1
    assert env.task.status == FAILED and ts.discount == 0.0 and ts.step_type == StepType.LAST
    # a straight chord leaves the 10 m corridor of a 50 m circle after ~sqrt(2 R c) = 32 m
    assert 20.0 < n * 0.05 * 1.4 < 60.0


def test_reaching_the_end_of_an_open_path_succeeds_with_discount_one():
    env = dm_env.load(paths.make_path("paper-line", length=100.0), random=0, time_limit=1000.0)
    pol = AutopilotPolicy(env.task.task, "pd")
    total, ts, _ = _run(env, pol, autopilot=True)
    assert env.task.status == FINISHED and ts.discount == 1.0
    assert env.task.progress >= env.task.task.end
    # the return is (about) the path length in design-speed steps: 1 per 0.05 m of new ground
    assert total == pytest.approx(env.task.task.end / 0.05, rel=0.1)
