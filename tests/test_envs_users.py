"""RL environments as a user meets them: one dtype, the episode limit in the spec, a populated vector info,
a MuJoCo-backed vector environment that matches the single one, a one-line rendering hint, `python -m`."""

from __future__ import annotations

import os
import subprocess
import sys

import gymnasium
import numpy as np
import pytest

import auv_mj  # noqa: F401  (registers the environments)
from auv_mj.envs.vector import PathFollowingVectorEnv

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
pytest.importorskip("dm_control")


def test_single_env_spaces_share_one_dtype_and_the_spec_has_the_episode_limit():
    env = gymnasium.make("auv_mj/PathFollowing-v0", time_limit=30.0)
    assert env.observation_space.dtype == env.action_space.dtype == np.float32
    assert env.spec is not None and env.spec.max_episode_steps == 600        # 30 s / 0.05 s
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    steps, truncated = 0, False
    while not truncated:
        obs, _, terminated, truncated, info = env.step(np.zeros(2, np.float32))
        steps += 1
        assert not terminated
    assert steps == env.spec.max_episode_steps and info["status"] == "running"
    env.close()


def test_vector_env_info_is_populated_and_its_spec_has_the_limit():
    env = gymnasium.make_vec("auv_mj/PathFollowing-v0", num_envs=4, time_limit=10.0)
    assert env.spec is not None and env.spec.max_episode_steps == 200
    assert env.single_observation_space.dtype == env.single_action_space.dtype == np.float32
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and list(info["status"]) == ["running"] * 4 and info["_status"].all()
    obs, _, _, _, info = env.step(np.zeros((4, 2), np.float32))
    assert set(info) >= {"status", "_status", "progress", "_progress"}
    assert np.all(info["progress"] > 0.0) and info["progress"].dtype == float
    env.close()


def test_mujoco_vector_env_steps_the_single_envs_plant():
    """Sub-environment i reset with seed s + i is the single (MuJoCo) environment reset with s + i: the same
    plant, so the same observations under the same actions."""
    n, seed = 3, 11
    vec = PathFollowingVectorEnv(num_envs=n, time_limit=20.0, plant="mujoco")
    singles = [gymnasium.make("auv_mj/PathFollowing-v0", time_limit=20.0) for _ in range(n)]
    obs, _ = vec.reset(seed=seed)
    got = [s.reset(seed=seed + i)[0] for i, s in enumerate(singles)]
    np.testing.assert_allclose(obs, np.array(got), atol=1e-6)
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(100):
        a = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        obs, rew, term, trunc, _ = vec.step(a)
        ref = [s.step(a[i]) for i, s in enumerate(singles)]
        worst = max(worst, float(np.max(np.abs(obs - np.array([r[0] for r in ref])))))
        np.testing.assert_allclose(rew, [r[1] for r in ref], atol=1e-4)
        assert list(term) == [r[2] for r in ref]
    assert worst < 1e-4, worst
    # the analytic vector environment is another plant: it drifts away from MuJoCo's
    ana = PathFollowingVectorEnv(num_envs=n, time_limit=20.0)
    a0 = ana.reset(seed=seed)[0]
    np.testing.assert_allclose(a0, np.array(got), atol=1e-6)
    vec.close()
    ana.close()


def test_rendering_without_a_backend_says_to_set_mujoco_gl():
    code = ("import gymnasium, auv_mj\n"
            "env = gymnasium.make('auv_mj/PathFollowing-v0', render_mode='rgb_array')\n"
            "env.reset(seed=0)\n"
            "try:\n    env.render()\nexcept RuntimeError as e:\n    print('ERR', e)\n")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT,
                         env={**env, "MUJOCO_GL": "disable"})
    line = next(x for x in res.stdout.splitlines() if x.startswith("ERR"))
    assert "MUJOCO_GL=egl" in line and "MUJOCO_GL=osmesa" in line


def test_python_dash_m_auv_mj_is_the_cli():
    res = subprocess.run([sys.executable, "-m", "auv_mj", "list", "controllers"], capture_output=True, text=True,
                         timeout=120, cwd=ROOT)
    assert res.returncode == 0 and "sta-sosmc" in res.stdout
