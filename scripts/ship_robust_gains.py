"""Equal-budget robust tuning of all four controllers; writes auv_mj/data/robust_gains.toml.

    python scripts/ship_robust_gains.py [--out runs/robust-tuning] [--population 20] [--iterations 25]
                                        [--seeds 4] [--duration 150] [--executor local]

For each controller this runs the same `auv-mj tune` invocation (docs/model.md §4.4):

    auv-mj tune paper-ellipse --also sinusoid --also bulb-turn --controller C --params P
        --preset robust --seeds 4 --max-saturation 0.05 --optimizer ssa --population 20
        --iterations 25 --seed 0 --plant analytic --set duration=150 --set dt=0.05

i.e. the gains P of controller C minimise the EXPECTED cost J = 10 (ISE x_e + ISE y_e) + 1e-4 int
N_dot^2 over the training set (the three paper paths in path following from the paper's start x
training seeds 0..3 of the `robust` preset: per-seed plant uncertainty, current, noise and
thruster fault), with a penalty for runs saturated more than 5 % of the time and for divergence.
Every controller gets the same optimiser, settings, seed and number of evaluations. Tuning runs
the compiled analytic plant; `tune` re-evaluates the best gains on MuJoCo (same runs) and the
difference goes into the provenance. Decision variables: each law's surface slope and hitting
gain, plus the boundary layer for the two laws that have one (it is what decides whether they
chatter under sensor noise); PD its two gains. With the navigation filter available the preset
turns it on (the contract's `robust`), and this script inherits that.

The result replaces auv_mj/data/robust_gains.toml (`--gains robust`), with a [provenance] table:
the command, the training scenarios and seeds, the budget, each controller's best cost on both
plants, and the auv-mj version.
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONTROLLERS = ("pd", "smc", "tsmc", "sta-sosmc")
PARAMS = {"pd": "k_p,k_d", "smc": "lam,K,boundary_layer", "tsmc": "beta,K,boundary_layer", "sta-sosmc": "K,Lambda"}
TRAINING = ("paper-ellipse", "sinusoid", "bulb-turn")


def command(ctrl: str, args, out: Path) -> list[str]:
    cmd = ["auv-mj", "tune", TRAINING[0]]
    for name in TRAINING[1:]:
        cmd += ["--also", name]
    return cmd + ["--controller", ctrl, "--params", PARAMS[ctrl], "--preset", args.preset, "--seeds", str(args.seeds),
                  "--max-saturation", str(args.max_saturation), "--optimizer", "ssa", "--population",
                  str(args.population), "--iterations", str(args.iterations), "--seed", "0", "--plant", "analytic",
                  "--set", f"duration={args.duration:g}", "--set", "dt=0.05", "--executor", args.executor,
                  "--out", str(out)]


def _q(cmd: list[str]) -> str:
    return " ".join(shlex.quote(c) for c in cmd)


def main() -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--out", default="runs/robust-tuning")
    ap.add_argument("--population", type=int, default=20)
    ap.add_argument("--iterations", type=int, default=25)
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--duration", type=float, default=150.0)
    ap.add_argument("--preset", default="robust")
    ap.add_argument("--max-saturation", type=float, default=0.05)
    ap.add_argument("--executor", default="local")
    ap.add_argument("--target", default=str(ROOT / "auv_mj" / "data" / "robust_gains.toml"))
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT))
    from auv_mj.io import atomic_files, manifests

    version = manifests.versions().get("auv-mj", "unknown")

    results = {}
    for ctrl in CONTROLLERS:
        out = Path(args.out) / ctrl
        cmd = command(ctrl, args, out)
        print("$", _q(cmd), flush=True)
        t0 = time.perf_counter()
        extra = ["--resume"] if (out / "checkpoint.json").exists() and not (out / "best.toml").exists() else []
        if not (out / "best.toml").exists():
            subprocess.run([sys.executable, "-m", "auv_mj.cli", *cmd[1:], *extra], check=True)
        best = tomllib.loads((out / "best.toml").read_text())
        results[ctrl] = (cmd, best, time.perf_counter() - t0)
        t = best["tuning"]
        print(f"  {ctrl}: J = {t['cost']:.6g} ({t['nfev']} evaluations), MuJoCo J = "
              f"{t.get('plant_check', {}).get('cost', float('nan')):.6g}; {t['x']}", flush=True)
    nfev = {c: r[1]["tuning"]["nfev"] for c, r in results.items()}
    assert len(set(nfev.values())) == 1, f"unequal budgets: {nfev}"
    runs_per_eval = len(TRAINING) * args.seeds
    doc: dict = {
        "status": "robust-tuned",
        "preset": args.preset,
        "command": _q(["python", "scripts/ship_robust_gains.py", "--population",
                       str(args.population), "--iterations", str(args.iterations), "--seeds", str(args.seeds),
                       "--duration", f"{args.duration:g}"]),
    }
    prov: dict = {
        "version": version, "optimizer": "ssa", "optimizer_seed": 0, "population": args.population,
        "iterations": args.iterations, "evaluations_per_controller": next(iter(nfev.values())),
        "runs_per_evaluation": runs_per_eval, "training_scenarios": list(TRAINING),
        "training_seeds": list(range(args.seeds)), "training_mode": "path following from the path's start",
        "duration_s": args.duration, "dt_s": 0.05, "plant": "analytic", "max_saturation": args.max_saturation,
        "cost": "J = 10 (ISE x_e + ISE y_e) + 1e-4 int N_dot^2, mean over the training runs",
    }
    for ctrl, (cmd, best, wall) in results.items():
        t = best["tuning"]
        check = t.get("plant_check", {})
        prov[ctrl] = {"command": _q(cmd), "params": PARAMS[ctrl].split(","), "best_cost": t["cost"],
                      "best_cost_mujoco": check.get("cost", float("nan")),
                      "mujoco_relative_difference": check.get("relative_difference", float("nan")),
                      "evaluations": t["nfev"], "wall_s": round(wall, 1)}
        doc[ctrl] = {k: float(v) for k, v in best["controller"]["gains"].items()
                     if k in PARAMS[ctrl].split(",")}
    doc["provenance"] = prov
    header = ("Heading-loop gains tuned for the expected cost under the robust preset, every controller with the\n"
              "same budget and optimiser (docs/model.md §4.4); regenerate with the command below\n"
              "(scripts/ship_robust_gains.py); `auv-mj reproduce` and `--gains robust` read this file.")
    atomic_files.write_toml(Path(args.target), doc, header=header)
    print(f"wrote {args.target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
