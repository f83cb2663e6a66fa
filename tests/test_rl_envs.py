"""Gymnasium environments: registration, check_env, the compiled vector environment (same task and
draws as the single environment), autoreset, the tracking camera, and the RL training smoke test."""

import os
import subprocess
import sys
import textwrap
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import auv_mj  # noqa: F401  (registers the environments)
from auv_mj._registration import ENV_ID
from auv_mj.envs.task import FAILED, OBSERVATION
from auv_mj.envs.vector import PathFollowingVectorEnv

try:   # the single environment runs the dm_control task (not installable on Python >= 3.13)
    from auv_mj.envs.gymnasium_env import PathFollowingEnv
except ModuleNotFoundError:
    PathFollowingEnv = None
needs_dm_control = pytest.mark.skipif(PathFollowingEnv is None, reason="dm-control is not installed")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _python(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          env={**os.environ, **env}, cwd=ROOT, timeout=300)


def test_import_registers_without_importing_gymnasium_or_dm_control():
    res = _python("""
        import sys, auv_mj
        assert "gymnasium" not in sys.modules and "dm_control" not in sys.modules, sorted(sys.modules)
        import gymnasium
        spec = gymnasium.spec("auv_mj/PathFollowing-v0")
        assert "dm_control" not in sys.modules
        print(spec.entry_point, spec.vector_entry_point)
    """)
    assert res.returncode == 0, res.stderr
    assert "auv_mj.envs.gymnasium_env:PathFollowingEnv auv_mj.envs.vector:PathFollowingVectorEnv" in res.stdout
    res = _python("import gymnasium, auv_mj; print(gymnasium.spec('auv_mj/PathFollowing-v0').id)")
    assert res.returncode == 0 and "auv_mj/PathFollowing-v0" in res.stdout, res.stderr


@needs_dm_control
def test_check_env_passes_without_warnings():
    env = gymnasium.make(ENV_ID, path="circle")
    with warnings.catch_warnings():
        warnings.simplefilter("error")     # check_env reports problems as warnings: make them failures
        check_env(env.unwrapped, skip_render_check=True)   # rendering: test_tracking_camera_...
    assert env.observation_space.shape == (len(OBSERVATION),)
    assert np.all(np.isfinite(env.observation_space.low)) and np.all(np.isfinite(env.observation_space.high))
    np.testing.assert_array_equal(env.action_space.low, [-1, -1])


@needs_dm_control
def test_terminated_on_failure_truncated_at_the_time_limit():
    env = PathFollowingEnv(path="circle", time_limit=3.0)
    env.reset(seed=0)
    n, done = 0, False
    while not done:
        _, _, terminated, truncated, info = env.step(np.array([0.5, 0.5]))
        n, done = n + 1, terminated or truncated
    assert truncated and not terminated and n == 60 and info["status"] == "running"
    env = PathFollowingEnv(path="circle", time_limit=120.0)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, info = env.step(np.array([1.0, 1.0]))
        done = terminated or truncated
    assert terminated and not truncated and info["status"] == "failed"


@needs_dm_control
def test_vector_env_is_the_single_env_on_the_analytic_plant():
    """Sub-environment i (seed s + i) meets the episode of the single environment seeded s + i:
    same start, vehicle and current, same task kernels; MuJoCo and the analytic plant agree to
    ~1e-11 over 10 s (tests/test_plants.py), so do observations and rewards."""
    venv = gymnasium.make_vec(ENV_ID, num_envs=3, path="circle")
    assert isinstance(venv.unwrapped, PathFollowingVectorEnv)
    assert venv.single_observation_space == PathFollowingEnv(path="circle").observation_space
    obs_v, _ = venv.reset(seed=10)
    singles = [PathFollowingEnv(path="circle") for _ in range(3)]
    obs_s = np.array([e.reset(seed=10 + i)[0] for i, e in enumerate(singles)])
    np.testing.assert_allclose(obs_v, obs_s, rtol=0, atol=1e-12)
    actions = np.array([[0.7, 0.5], [0.6, 0.6], [0.5, 0.7]])
    total_v = np.zeros(3)
    total_s = np.zeros(3)
    for _ in range(200):
        obs_v, r_v, term_v, trunc_v, _ = venv.step(actions)
        steps = [e.step(actions[i]) for i, e in enumerate(singles)]
        total_v += r_v
        total_s += [s[1] for s in steps]
        assert venv.observation_space.contains(obs_v)
    np.testing.assert_allclose(obs_v, np.array([s[0] for s in steps]), rtol=0, atol=1e-8)
    np.testing.assert_allclose(total_v, total_s, rtol=1e-9)
    assert np.all(total_v > 10.0)    # the three vehicles made progress


def _drive_until_one_fails(venv):
    """Full thrust ahead for env 0 (leaves the circle's corridor), gentle forward for the others."""
    actions = np.array([[1.0, 1.0], [0.66, 0.6], [0.66, 0.6]])
    for k in range(2000):
        obs, reward, terminated, truncated, info = venv.step(actions)
        if terminated[0]:
            return k, obs, reward, terminated, truncated, info, actions
    raise AssertionError("env 0 never left the corridor")


@needs_dm_control
def test_next_step_autoreset():
    venv = PathFollowingVectorEnv(3, path="circle")
    venv.reset(seed=0)
    _, obs, reward, terminated, truncated, info, actions = _drive_until_one_fails(venv)
    assert venv.status[0] == FAILED and not terminated[1:].any() and "final_obs" not in info   # NEXT_STEP
    assert info["status"][0] == "failed" and list(info["status"][1:]) == ["running"] * (venv.num_envs - 1)
    assert abs(obs[0, 1]) == pytest.approx(venv.task.config.corridor)    # clipped at the corridor
    # the next step starts env 0's second episode: reset observation, reward 0, no flags; its start
    # is the single environment's second episode with the same seed
    obs, reward, terminated, truncated, _ = venv.step(actions)
    single = PathFollowingEnv(path="circle")
    single.reset(seed=0)
    second, _ = single.reset()
    np.testing.assert_allclose(obs[0], second, rtol=0, atol=1e-12)
    assert reward[0] == 0.0 and not terminated[0] and not truncated[0]


def test_same_step_autoreset_hands_back_the_final_observation():
    venv = PathFollowingVectorEnv(3, path="circle", autoreset_mode=AutoresetMode.SAME_STEP)
    venv.reset(seed=0)
    _, obs, _, terminated, _, info, _ = _drive_until_one_fails(venv)
    assert info["_final_obs"].tolist() == [True, False, False]
    assert abs(info["final_obs"][0][1]) == pytest.approx(venv.task.config.corridor)
    assert abs(obs[0, 1]) <= venv.task.config.init_offset      # already the new episode


@needs_dm_control
def test_tracking_camera_shows_the_hull_in_the_centre(tmp_path):
    """Rendered in a subprocess (the OpenGL backend is fixed at import): EGL, else OSMesa, else skip."""
    code = """
        import numpy as np, gymnasium, auv_mj, warnings
        from gymnasium.utils.env_checker import check_env
        env = gymnasium.make("auv_mj/PathFollowing-v0", path="circle", render_mode="rgb_array", width=160,
                             height=120)
        check_env(env.unwrapped)                       # including its render check
        env.reset(seed=0)
        for _ in range(40):
            env.step(np.array([0.8, 0.5]))
        frame = env.render()
        np.save("{out}", frame)
    """
    last = ""
    for backend in ("egl", "osmesa"):
        out = tmp_path / f"{backend}.npy"
        res = _python(code.format(out=out), MUJOCO_GL=backend)
        if res.returncode == 0:
            frame = np.load(out)
            break
        last = res.stderr.strip().splitlines()[-1] if res.stderr.strip() else ""
    else:
        pytest.skip(f"no OpenGL backend (tried MUJOCO_GL=egl, osmesa): {last}")
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    # the hull (yellow, R and G high, B low) covers the centre; the water around is blue
    centre = frame[57:63, 77:83].astype(int)      # the hull is ~45 x 15 px here, in any heading
    border = np.concatenate([frame[:10].reshape(-1, 3), frame[-10:].reshape(-1, 3)]).astype(int)
    hull = (centre[..., 0] > 150) & (centre[..., 2] < 100)
    assert hull.mean() > 0.8
    assert ((border[:, 0] > 150) & (border[:, 2] < 100)).mean() < 0.05
    assert np.abs(centre.mean(axis=(0, 1)) - border.mean(axis=0)).max() > 60


@needs_dm_control
def test_rl_example_trains_and_compares_with_the_baselines(tmp_path):
    """A few seconds of training with stable-baselines3 (the ``rl`` extra), end to end."""
    pytest.importorskip("stable_baselines3")
    res = subprocess.run([sys.executable, "-m", "auv_mj.envs.train_rl", "--steps", "512",   # the installed module
                          "--envs", "4", "--episodes", "1", "--time-limit", "10", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert res.returncode == 0, res.stderr[-3000:]
    import json

    result = json.loads((tmp_path / "result.json").read_text())
    assert set(result["returns"]) == {"ppo", "pd", "sta-sosmc", "random"}
    assert result["seeds"] == [1000]
    # 10 s = 200 steps: the baselines earn ~1 per step on the path
    for name in ("pd", "sta-sosmc"):
        assert 150.0 < result["returns"][name]["mean"] <= 200.0
    assert (tmp_path / "policy.zip").exists()


def test_vector_rewards_lie_in_0_1_and_observations_in_the_space_under_random_actions():
    """r = p (1 - w_y c - w_psi h) with p, c, h in [0, 1] and w_y + w_psi <= 1: in [0, 1] always, so
    leaving the corridor early can never pay; observations are clipped to the (finite) bounds."""
    venv = PathFollowingVectorEnv(256, path="sinusoid", threads=2)
    venv.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(300):
        obs, reward, _, _, _ = venv.step(rng.uniform(-1.0, 1.0, size=(256, 2)))
        assert np.all((reward >= 0.0) & (reward <= 1.0))
        assert venv.observation_space.contains(obs)
    venv.close()
    assert venv.progress.max() < 20.0     # random thrust makes (almost) no headway
