"""The ``auv-mj`` command line (contracts: shared/contracts.md).

Exit codes: 0 done; 2 bad input or usage (one line on stderr, no traceback, nothing half-written);
1 an internal failure (with a traceback). A diverged simulation is a result, not a failure.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")  # headless: dm_control must not look for a display

from auv_mj.errors import ConfigError  # noqa: E402

__all__ = ["main", "build_parser"]


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as one line and exit status 2."""

    def error(self, message: str):  # noqa: D401
        raise ConfigError(f"{self.prog}: {message}")


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0 (got {text!r})") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0 (got {text!r})")
    return value


# -- commands -------------------------------------------------------------------------------------

def cmd_maneuver(args) -> int:
    from auv_mj import maneuvers, outputs, plants, recording
    from auv_mj.vehicle import load_vehicle

    if args.name not in maneuvers.MANEUVERS:
        raise ConfigError(f"unknown manoeuvre '{args.name}' (one of: {', '.join(maneuvers.MANEUVERS)})",
                          key="NAME")
    if args.dt > 1.0:
        raise ConfigError(f"--dt must be in (0, 1] s (got {args.dt})")
    duration = args.duration if args.duration is not None else maneuvers.MANEUVERS[args.name].duration
    if duration / args.dt > 5e7:
        raise ConfigError(f"--duration/--dt gives more than 5e7 steps ({duration / args.dt:.3g})")
    params = load_vehicle(args.vehicle)
    plant = plants.make_plant(args.plant, params, dt=args.dt)
    result = maneuvers.run_maneuver(args.name, plant, duration=duration)
    out = outputs.output_dir(args.out, f"{args.name}-{args.plant}")
    outputs.write_csv(out / "trajectory.csv", result.columns)
    outputs.write_json(out / "summary.json", result.summary)
    c = result.columns
    rec = recording.RunRecording(f"{args.name}-{args.plant}")
    rec.vehicle(c["t"], c["x"], c["y"], c["psi"], params.semi_axes)
    rec.series("position", c["t"], {"x": c["x"], "y": c["y"]})
    rec.series("heading", c["t"], {"psi": c["psi"]})
    rec.series("velocity", c["t"], {"u": c["u"], "v": c["v"], "r": c["r"]})
    rec.series("thrust", c["t"], {"thrust_port": c["thrust_port"], "thrust_stbd": c["thrust_stbd"]})
    rec.save(out / "run.rrd")
    _print_summary(result.summary)
    print(f"wrote {out}/trajectory.csv, summary.json, run.rrd")
    return 0


def _scenario_from_args(args, extra: list[str] | None = None):
    """Load SCENARIO with the CLI's shortcuts applied as overrides (--set wins over shortcuts)."""
    from auv_mj.scenario import load_scenario

    overrides = list(extra or [])
    if getattr(args, "controller", None):
        overrides.append(f"controller.name={args.controller}")
    if getattr(args, "seed", None) is not None:
        if args.seed < 0:
            raise ConfigError(f"--seed must be >= 0 (got {args.seed})")
        overrides.append(f"seed={args.seed}")
    if getattr(args, "duration", None) is not None:
        overrides.append(f"duration={args.duration}")
    overrides.extend(getattr(args, "set", None) or [])
    return load_scenario(args.scenario, overrides)


def cmd_run(args) -> int:
    import time

    from auv_mj import artifacts, outputs
    from auv_mj.simulation import simulate

    scenario = _scenario_from_args(args)
    t0 = time.perf_counter()
    (result,) = simulate([scenario], plant=args.plant)
    wall = time.perf_counter() - t0
    out = outputs.output_dir(args.out, f"{scenario.name}-{scenario.controller.name}-{args.plant}")
    artifacts.write_run(result, out)
    m = result.metrics
    print(f"{scenario.name} / {scenario.controller.name} / {args.plant} / seed {scenario.seed}: "
          f"{result.status}{' (' + result.reason + f' at t = {result.diverged_at:g} s)' if result.reason else ''}"
          f"  [{wall:.2f} s wall for {scenario.duration:g} s simulated]")
    for key in ("ise", "iae", "rmse"):
        print(f"  {key.upper():<5s} x_e {m[key]['x_e']:10.4g}   y_e {m[key]['y_e']:10.4g}")
    print(f"  control TV {m['control_tv']:.4g} N m, saturation {100 * m['saturation_fraction']:.3g} %, "
          f"settling {m['settling_time']:.4g} s")
    print(f"wrote {out}/trajectory.csv, metrics.json, run.rrd")
    return 0


def _print_summary(summary: dict) -> None:
    for key, value in summary.items():
        if isinstance(value, float):
            value = f"{value:.4g}"
        elif isinstance(value, list):
            value = "[" + ", ".join(f"{v:.3g}" if isinstance(v, float) else str(v) for v in value) + "]"
        print(f"  {key:<38s} {value}")


def cmd_list(args) -> int:
    from auv_mj import maneuvers
    from auv_mj.vehicle import list_vehicles

    what = args.what
    if what == "vehicles":
        for name in list_vehicles():
            print(name)
    elif what == "maneuvers":
        for m in maneuvers.MANEUVERS.values():
            print(f"{m.name:<16s} {m.description} (default {m.duration:g} s)")
    else:
        registry = _optional_registry(what)
        for name, text in registry.items():
            print(f"{name:<16s} {text}")
    return 0


def _optional_registry(what: str) -> dict[str, str]:
    if what == "scenarios":
        from auv_mj import scenario
        return scenario.describe_builtin()
    if what == "controllers":
        import controllers
        return controllers.describe()
    raise ConfigError(f"unknown list '{what}'")


def cmd_view(args) -> int:
    import subprocess

    for f in args.files:
        if not Path(f).is_file():
            raise ConfigError("file not found", source=f)
    exe = Path(sys.executable).with_name("rerun")
    cmd = [str(exe) if exe.exists() else "rerun", *args.files]
    try:
        return subprocess.call(cmd)
    except FileNotFoundError:
        raise ConfigError("the Rerun viewer ('rerun') is not on PATH; install rerun-sdk==0.41.*") from None


def cmd_bench(args) -> int:
    import json

    from auv_mj import bench

    report = bench.run_benchmarks(quick=args.quick)
    if args.json:
        from auv_mj.outputs import to_jsonable
        print(json.dumps(to_jsonable(report), indent=2))
    else:
        print(bench.format_report(report))
    return 0


# -- parser ---------------------------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="auv-mj", description="MuJoCo AUV path-following simulator and control lab.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("maneuver", help="open-loop standard manoeuvre (turning-circle, zigzag, surge-step)")
    p.add_argument("name", metavar="NAME", help="turning-circle | zigzag | surge-step")
    p.add_argument("--plant", choices=["mujoco", "analytic"], default="mujoco")
    p.add_argument("--vehicle", default="flatfish-185", help="built-in vehicle name or a .toml file")
    p.add_argument("--duration", type=_positive_float, default=None, help="simulated time [s]")
    p.add_argument("--dt", type=_positive_float, default=0.01, help="physics time step [s]")
    p.add_argument("--out", default=None, help="output folder (default: runs/<timestamp>-NAME)")
    p.set_defaults(func=cmd_maneuver)

    p = sub.add_parser("run", help="one closed-loop run")
    p.add_argument("scenario", metavar="SCENARIO", help="built-in scenario name or a .toml file")
    p.add_argument("--controller", default=None, help="pd | smc | tsmc | sta-sosmc")
    p.add_argument("--plant", choices=["mujoco", "analytic"], default="mujoco")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--duration", type=_positive_float, default=None, help="simulated time [s]")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. controller.gains.k_p=80 (repeatable)")
    p.add_argument("--out", default=None, help="output folder (default: runs/<timestamp>-...)")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("list", help="what is built in")
    p.add_argument("what", choices=["scenarios", "controllers", "vehicles", "maneuvers"])
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("view", help="open .rrd files in the Rerun viewer")
    p.add_argument("files", nargs="+", metavar="FILE.rrd")
    p.set_defaults(func=cmd_view)

    p = sub.add_parser("bench", help="performance figures, as ratios measured in one run")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--quick", action="store_true", help="shorter measurements (smoke test)")
    p.set_defaults(func=cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"auv-mj: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("auv-mj: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
