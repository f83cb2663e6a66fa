"""What a user of the command line touches: consistent options, informative lists and messages."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from auv_mj import bench, cli
from auv_mj.errors import ConfigError
from auv_mj.guidance import legs
from auv_mj.physics import maneuvers


def _help(capsys, *argv) -> str:
    with pytest.raises(SystemExit):
        cli.main([*argv, "--help"])
    return " ".join(capsys.readouterr().out.split())


def test_every_plant_option_defaults_to_mujoco(capsys):
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    seen = 0
    for name, p in sub.choices.items():
        for action in p._actions:
            if "--plant" in action.option_strings:
                seen += 1
                default = action.default or "mujoco"          # reproduce: None = mujoco (its help says so)
                assert default == "mujoco", name
                if action.default is None:
                    assert "default: mujoco" in action.help
    assert seen >= 5


def test_tune_help_states_required_without_a_default_and_has_duration(capsys):
    text = _help(capsys, "tune")
    assert "(required)" in text and "(required) (default: none)" not in text
    assert "--duration DURATION simulated horizon of every training run [s]" in text


def test_bench_only_lists_its_sections(capsys):
    assert cli.BENCH_SECTIONS == bench.SECTIONS
    assert f"of: {', '.join(bench.SECTIONS)}" in _help(capsys, "bench")


def test_tune_duration_is_applied_to_every_training_run(tmp_path, capsys):
    out = tmp_path / "t"
    code = cli.main(["tune", "circle", "--controller", "pd", "--population", "2", "--iterations", "1",
                     "--duration", "3", "--plant", "analytic", "--executor", "serial", "--out", str(out)])
    assert code == 0
    ckpt = json.loads((out / "checkpoint.json").read_text())
    assert "duration=3.0" in json.dumps(ckpt)


def test_list_scenarios_and_vehicles_show_the_facts_a_user_chooses_by(capsys):
    assert cli.main(["list", "scenarios"]) == 0
    rows = {line.split()[0]: line for line in capsys.readouterr().out.splitlines()}
    assert re.search(r"circle\s+630 s\s+1 m/s\s+314\.2 m loop", rows["circle"])
    assert re.search(r"bulb-turn\s+330 s\s+1 m/s\s+328\.5 m ", rows["bulb-turn"])
    assert cli.main(["list", "vehicles"]) == 0
    rows = {line.split()[0]: line for line in capsys.readouterr().out.splitlines()}
    assert re.search(r"flatfish-185\s+185 kg\s+2 m\s+-150 \.\. 150 N\s+0\.3 m", rows["flatfish-185"])


def test_turn_radius_error_gives_a_radius_that_fits_every_pair():
    # legs of 40, 30, 8 and 30 m: the first pair that fails (1-2) would allow ~8 m, the 8 m leg needs less
    pts = [(0, 0), (40, 0), (40, 30), (48, 30), (48, 60)]
    with pytest.raises(ConfigError) as info:
        legs.WaypointLegs(pts, turn_radius=20.0)
    msg = str(info.value)
    assert "between waypoints 1 and 2" in msg
    r = float(re.search(r"largest radius that fits between all the waypoints: ([0-9.]+) m", msg).group(1))
    legs.WaypointLegs(pts, turn_radius=r)                            # fits everywhere
    # what the pair alone would allow does not fit the next pair
    p = np.asarray(pts, float)
    d = np.diff(p, axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    defl = np.concatenate([[0.0], np.diff(heading), [0.0]])
    pair_only = legs._largest_fitting_radius(30.0, defl[1], defl[2], 20.0, 10.0)
    assert pair_only > 1.5 * r
    with pytest.raises(ConfigError):
        legs.WaypointLegs(pts, turn_radius=pair_only)


def test_a_zigzag_that_never_makes_the_second_switch_warns():
    t = np.linspace(0.0, 60.0, 601)
    angle = np.radians(10.0)
    unstable = 0.01 * t                     # keeps turning the first way: the second switch never comes
    s = maneuvers.zigzag_summary(t, unstable, angle)
    assert s["overshoot_angles_deg"] == [] and len(s["switch_times_s"]) == 1
    assert len(s["warnings"]) == 1 and "never reached the second switch (-10 deg" in s["warnings"][0]
    stable = np.radians(15.0) * np.sin(2 * np.pi * t / 30.0)
    assert maneuvers.zigzag_summary(t, stable, angle)["warnings"] == []
