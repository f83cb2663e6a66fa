"""The command line explains itself: --version, help with descriptions, defaults and examples, errors
that name the option the user typed with one prefix, and option values that start with '-'."""

from __future__ import annotations

import argparse
import subprocess
import sys
from importlib import metadata

import pytest

from auv_mj import cli

COMMANDS = sorted(cli.build_parser()._subparsers._group_actions[0].choices)


def _options(p: argparse.ArgumentParser):
    return [a for a in p._actions if a.option_strings and not isinstance(a, (argparse._HelpAction,
                                                                             argparse._VersionAction))]


def test_version_matches_the_installed_distribution():
    res = subprocess.run([sys.executable, "-m", "auv_mj.cli", "--version"], capture_output=True, text=True)
    assert res.returncode == 0 and res.stdout.strip() == f"auv-mj {metadata.version('auv-mj')}"


def test_top_level_help_lists_every_command_with_a_summary(capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["--help"])
    assert exit_.value.code == 0
    text = capsys.readouterr().out
    assert "--version" in text and "example:" in text
    sub = cli.build_parser()._subparsers._group_actions[0]
    helps = {a.dest: a.help for a in sub._choices_actions}
    for name in COMMANDS:
        assert name in text and helps[name], name


@pytest.mark.parametrize("name", COMMANDS)
def test_every_subcommand_has_a_description_defaults_and_an_example(name, capsys):
    parser = cli.build_parser()._subparsers._group_actions[0].choices[name]
    assert parser.description and parser.description.endswith(".")
    assert parser.epilog.startswith("example:") and f"auv-mj {name}" in parser.epilog
    formatter = parser._get_formatter()
    for action in _options(parser):
        text = formatter._expand_help(action) if action.help else ""
        # every option states its default, or that it is required (no "(default: none)" there)
        assert ("(required)" in text) if action.required else ("default" in text), (name, action.option_strings, text)
        if action.default not in (None, False, [], argparse.SUPPRESS) and "%(default)" in \
                formatter._get_help_string(action):
            assert str(action.default) in text
    with pytest.raises(SystemExit):
        cli.main([name, "--help"])
    shown = capsys.readouterr().out
    assert parser.description.split(":")[0] in " ".join(shown.split()) and "example:" in shown


def test_errors_name_the_option_typed_with_one_prefix(capsys):
    cases = [
        (["run", "circle", "--controller", "foo"], "auv-mj: error: --controller: unknown controller 'foo'"),
        (["run", "circle", "--duration", "0.01"], "auv-mj: error: --duration: must be at least one control period"),
        (["compare", "circle", "--controllers", "pd,foo"], "auv-mj: error: --controllers: unknown controller"),
        (["tune", "circle", "--controller", "pd", "--population", "1"], "auv-mj: error: --population must be"),
        (["list", "foo"], "auv-mj list: error: argument what: invalid choice: 'foo'"),
        (["tune", "circle"], "auv-mj tune: error: the following arguments are required: --controller"),
        (["run", "circle", "--nope"], "auv-mj run: error: unrecognized arguments: --nope"),
    ]
    for argv, start in cases:
        assert cli.main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(start) and err.count("auv-mj") == 1 + err.count("'auv-mj "), err
        assert "--set controller.name" not in err


def test_values_that_start_with_a_minus_are_option_values(tmp_path, capsys):
    parser = cli.build_parser()
    join = cli._join_option_values
    assert join(parser, ["tune", "c", "--weights", "-1,10,0"]) == ["tune", "c", "--weights=-1,10,0"]
    assert join(parser, ["run", "c", "--set", "-x", "--seed", "-3"]) == ["run", "c", "--set=-x", "--seed=-3"]
    assert join(parser, ["run", "c", "--out", "--overwrite"]) == ["run", "c", "--out", "--overwrite"]
    # --weights -1,10,0 reaches the weights check (it was read as an unknown option)
    assert cli.main(["tune", "circle", "--controller", "pd", "--weights", "-1,10,0"]) == 2
    assert "--weights: W1 must be a finite number >= 0 (got -1.0)" in capsys.readouterr().err
    # a negative moment in exponent form and a negative --set value work end to end
    out = tmp_path / "m"
    assert cli.main(["maneuver", "turning-circle", "--moment", "-4e1", "--plant", "analytic", "--duration", "5",
                     "--out", str(out)]) == 0
    from auv_mj.io.atomic_files import read_csv

    assert read_csv(out / "trajectory.csv")["r"][-1] < 0          # a starboard (clockwise) turn
    out = tmp_path / "r"
    assert cli.main(["run", "circle", "--plant", "analytic", "--duration", "5", "--set", "initial_state=[0, -1, 0, "
                     "0, 0, 0]", "--set", "disturbance.current=[-0.1, 0]", "--out", str(out)]) == 0
    import json

    cfg = json.loads((out / "metrics.json").read_text())["config"]
    assert cfg["initial_state"][1] == -1.0 and cfg["disturbance"]["current"] == [-0.1, 0.0]
