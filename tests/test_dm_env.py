"""The dm_control environment: specs, determinism, same physics as the plant, a sane reward."""

import math

import numpy as np
import pytest

pytest.importorskip("dm_control", reason="dm-control is not installed (no labmaze wheel for this Python)")

from auv_mj.envs import dmc as dm_env  # noqa: E402
from auv_mj.physics import plants  # noqa: E402
from auv_mj.physics.vehicle import load_vehicle  # noqa: E402


def test_specs_follow_the_model():
    env = dm_env.load("circle", random=0)
    a = env.action_spec()
    np.testing.assert_array_equal(a.minimum, [-150.0, -150.0])
    np.testing.assert_array_equal(a.maximum, [150.0, 150.0])
    shapes = {k: v.shape for k, v in env.observation_spec().items()}
    assert shapes == {"path_errors": (2,), "heading_error": (2,), "velocity": (3,), "curvature": (1,),
                      "speed_error": (1,)}
    ts = env.reset()
    assert abs(ts.observation["path_errors"][1]) <= dm_env.INIT_OFFSET
    assert ts.observation["curvature"][0] == pytest.approx(1 / 50.0, rel=1e-6)


def test_same_seed_same_episode():
    def episode(seed):
        env = dm_env.load("paper-ellipse", random=seed, time_limit=5.0)
        ts, out = env.reset(), []
        while not ts.last():
            ts = env.step([100.0, 80.0])
            out.append(np.concatenate([ts.observation["path_errors"], [ts.reward]]))
        return np.array(out)

    np.testing.assert_array_equal(episode(3), episode(3))
    assert not np.array_equal(episode(3), episode(4))


def test_environment_steps_the_auv_mj_plant():
    env = dm_env.load("circle", random=1, time_limit=10.0)
    env.reset()
    start = env.physics.body_state()
    plant = plants.MujocoPlant(load_vehicle())
    plant.reset(start)
    for _ in range(100):
        env.step([120.0, 60.0])
        plant.step(np.array([[120.0, 60.0]]), nstep=5)
    np.testing.assert_allclose(env.physics.body_state(), plant.state[0], rtol=0, atol=1e-10)
    np.testing.assert_allclose(env.physics.thrust(), [120.0, 60.0])


def _pd_policy(obs):
    """A heading PD on the observation: steer towards psi_F + approach angle (units of N)."""
    y1 = obs["path_errors"][1]
    dpsi = math.atan2(obs["heading_error"][0], obs["heading_error"][1])
    e = dpsi + 0.8 * math.tanh(0.2 * y1)
    N = -200.0 * e - 260.0 * (obs["velocity"][2] - obs["curvature"][0])
    common = 85.0 - 100.0 * obs["speed_error"][0]
    d = N / (2 * 0.3)
    return np.clip([common - d, common + d], -150.0, 150.0)


def test_a_path_following_policy_earns_the_reward_and_doing_nothing_does_not():
    env = dm_env.load("circle", random=2, time_limit=60.0)
    ts, good = env.reset(), []
    while not ts.last():
        ts = env.step(_pd_policy(ts.observation))
        good.append(ts.reward)
    ts, idle = env.reset(), []
    while not ts.last():
        ts = env.step([0.0, 0.0])
        idle.append(ts.reward)
    assert np.mean(good[-400:]) > 0.8
    assert np.mean(idle) < 0.2
