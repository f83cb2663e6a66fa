"""Tune all four controllers with the same procedure and budget and ship the gains.

    python scripts/ship_tuned_gains.py [--out runs/shipped-tuning] [--population 20] [--iterations 30]

For each controller this runs `auv-mj tune` (salp swarm, the controller's two default decision
variables, cost J = 10 (ISE x_e + ISE y_e) + 1e-4 int N_dot^2, averaged over Table 1's scenarios
paper-ellipse and sinusoid under the paper's disturbance set), then writes
auv_mj/data/tuned_gains.toml with the resulting gains and the exact commands. Physics runs at
dt = 0.05 s (RK4; the plant's integration error at that step is below 1e-7 m over a 60 s turning
circle, so the cost landscape is that of dt = 0.01 s) to keep the four tunings to minutes.
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONTROLLERS = ("pd", "smc", "tsmc", "sta-sosmc")


def main() -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--out", default="runs/shipped-tuning")
    ap.add_argument("--population", type=int, default=20)
    ap.add_argument("--iterations", type=int, default=30)
    ap.add_argument("--executor", default="local")
    args = ap.parse_args()
    commands, gains = {}, {}
    for ctrl in CONTROLLERS:
        out = Path(args.out) / ctrl
        cmd = ["auv-mj", "tune", "paper-ellipse", "--also", "sinusoid", "--controller", ctrl,
               "--optimizer", "ssa", "--population", str(args.population), "--iterations", str(args.iterations),
               "--seed", "0", "--set", "disturbance.preset=paper", "--set", "dt=0.05",
               "--executor", args.executor, "--out", str(out)]
        print("$", " ".join(shlex.quote(c) for c in cmd), flush=True)
        subprocess.run([sys.executable, "-m", "auv_mj.cli", *cmd[1:]], check=True)
        best = tomllib.loads((out / "best.toml").read_text())
        x = best["tuning"]["x"]
        gains[ctrl] = x
        commands[ctrl] = " ".join(shlex.quote(c) for c in cmd)
        print(f"  {ctrl}: J = {best['tuning']['cost']:.6g}, {x}", flush=True)
    lines = [
        "# Heading-loop gains used by `auv-mj reproduce` (and by `--gains tuned`).",
        "#",
        "# Every controller tuned by the same procedure with the same budget: salp swarm (SSA.m-faithful),",
        f"# population {args.population} x {args.iterations} iterations, its two default decision variables,",
        "# J = 10 (ISE x_e + ISE y_e) + 1e-4 int N_dot^2 averaged over paper-ellipse and sinusoid under the",
        "# paper's disturbance set. Written by scripts/ship_tuned_gains.py; the commands are below.",
        "",
        'status = "ssa-tuned"',
        f'command = "python scripts/ship_tuned_gains.py --population {args.population} --iterations {args.iterations}"',
        "",
    ]
    for ctrl in CONTROLLERS:
        lines.append(f"[{ctrl}]")
        lines.append(f"# {commands[ctrl]}")
        for k, v in gains[ctrl].items():
            lines.append(f"{k} = {v!r}")
        lines.append("")
    target = ROOT / "auv_mj" / "data" / "tuned_gains.toml"
    target.write_text("\n".join(lines))
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
