"""Train a path-following policy with Stable-Baselines3 PPO and compare it with PD and STA-SOSMC.

Needs the ``rl`` extra (``pip install -e ".[rl]"``: stable-baselines3 and torch).

Training runs on the compiled vector environment (`auv_mj.envs.vector`, analytic plant, a new
randomised vehicle every episode) through `auv_mj.envs.sb3.VecEnvAdapter`, with observations
normalised by SB3's ``VecNormalize``. Evaluation runs on the **MuJoCo** environment
``auv_mj/PathFollowing-v0`` (so the policy is also tested on the other plant) over the same seeds for
every policy: the trained agent, the project's autopilot with the PD and the STA-SOSMC heading laws
(shipped tuned gains, `auv_mj.envs.scripted_policies.AutopilotPolicy`), and uniformly random actions.

Writes ``OUT/policy.zip`` (the PPO model), ``OUT/vecnormalize.pkl`` (observation statistics),
``OUT/result.json`` (returns per policy: per seed, mean, std; settings; wall times) and prints a
table. Example::

    python scripts/train_rl.py --path circle --steps 1000000 --out runs/rl
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

# this script never renders: keep dm_control from probing for a display (the library leaves MUJOCO_GL alone)
os.environ.setdefault("MUJOCO_GL", "disable")


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--path", default="circle", help="built-in path (auv-mj list)")
    p.add_argument("--steps", type=int, default=1_000_000, help="training steps (all vehicles together)")
    p.add_argument("--envs", type=int, default=32, help="vehicles in the training vector environment")
    p.add_argument("--episodes", type=int, default=5, help="evaluation episodes (seeds 1000, 1001, ...)")
    p.add_argument("--time-limit", type=float, default=60.0, help="episode length [s]")
    p.add_argument("--seed", type=int, default=0, help="training seed")
    p.add_argument("--out", default="runs/rl", help="output folder")
    return p.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.vec_env import VecNormalize
    except ImportError as exc:
        print(f"train_rl.py: needs the rl extra (pip install -e '.[rl]'): {exc}", file=sys.stderr)
        return 2
    import gymnasium

    import auv_mj  # noqa: F401  (registers auv_mj/PathFollowing-v0)
    from auv_mj.envs.sb3 import make_vec_env
    from auv_mj.envs.scripted_policies import AutopilotPolicy, evaluate

    torch.set_num_threads(1)          # small networks: threads cost more than they give
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    venv = VecNormalize(make_vec_env(args.envs, path=args.path, time_limit=args.time_limit),
                        norm_obs=True, norm_reward=True, gamma=0.99)
    venv.seed(args.seed)
    n_steps = max(min(128, args.steps // args.envs // 2), 16)
    model = PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=min(1024, n_steps * args.envs), n_epochs=5,
                learning_rate=5e-4, gamma=0.99, gae_lambda=0.95, seed=args.seed, verbose=0, device="cpu",
                policy_kwargs=dict(net_arch=[64, 64], log_std_init=-0.5))
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.steps)
    train_wall = time.perf_counter() - t0
    model.save(out / "policy.zip")
    venv.save(str(out / "vecnormalize.pkl"))
    venv.training = False

    env = gymnasium.make("auv_mj/PathFollowing-v0", path=args.path, time_limit=args.time_limit)
    task = env.unwrapped.task.task  # pyright: ignore[reportAttributeAccessIssue]
    seeds = list(range(1000, 1000 + args.episodes))
    rng = np.random.default_rng(args.seed)
    policies = {
        "ppo": lambda obs: model.predict(venv.normalize_obs(obs.astype(np.float32)), deterministic=True)[0],
        "pd": AutopilotPolicy(task, "pd"),
        "sta-sosmc": AutopilotPolicy(task, "sta-sosmc"),
        "random": lambda obs: rng.uniform(-1.0, 1.0, 2),
    }
    t0 = time.perf_counter()
    returns = {name: evaluate(env, pol, seeds) for name, pol in policies.items()}
    eval_wall = time.perf_counter() - t0
    steps_per_episode = round(args.time_limit / task.config.control_period)
    result = {
        "path": args.path, "training_steps": args.steps, "training_envs": args.envs, "seed": args.seed,
        "time_limit_s": args.time_limit, "max_return": steps_per_episode, "seeds": seeds,
        "training_plant": "analytic (compiled vector env)", "evaluation_plant": "mujoco",
        "train_wall_s": train_wall, "eval_wall_s": eval_wall,
        "returns": {name: {"per_seed": r.tolist(), "mean": float(r.mean()), "std": float(r.std())}
                    for name, r in returns.items()},
    }
    tmp = out / "result.json.tmp"
    tmp.write_text(json.dumps(result, indent=2) + "\n")
    os.replace(tmp, out / "result.json")
    print(f"{args.path}: {len(seeds)} episodes of {args.time_limit:g} s (max return {steps_per_episode}), "
          f"PPO trained {args.steps} steps in {train_wall:.0f} s")
    print(f"{'policy':<10} {'mean return':>12} {'std':>8}")
    for name, r in returns.items():
        print(f"{name:<10} {r.mean():12.1f} {r.std():8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
