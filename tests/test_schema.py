"""Run files carry their units: trajectory.csv.schema.json and metrics.json.schema.json, generated from the
declarations in auv_mj.io.schema; psi stays continuous beside a wrapped heading column."""

from __future__ import annotations

import json

import numpy as np
import pytest

from auv_mj.experiments import hil
from auv_mj.io import artifacts, atomic_files, schema
from auv_mj.loop.scenario import load_scenario
from auv_mj.loop.simulation import LOG_COLUMNS, simulate
from auv_mj.physics.maneuvers import STATE_COLUMNS


@pytest.mark.parametrize("columns", [LOG_COLUMNS, hil.LOG_COLUMNS, STATE_COLUMNS], ids=["run", "hil", "maneuver"])
def test_every_logged_column_has_a_declared_unit(columns):
    doc = schema.trajectory_schema(list(columns), strict=True)      # KeyError names an undeclared column
    assert all(doc["properties"][c]["x-unit"] for c in columns)


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    # two laps of a small circle under the robust preset: psi passes 2 pi, draws and a fault are recorded
    out = tmp_path_factory.mktemp("run")
    (out / "small.toml").write_text('name = "small"\nduration = 100.0\n[path]\ntype = "circle"\nradius = 10.0\n')
    s = load_scenario(str(out / "small.toml"), ["dt=0.05", "disturbance.preset=robust", "metrics.transient=20"])
    (r,) = simulate([s], plant="analytic")
    (out / "small.toml").unlink()
    artifacts.write_run(r, out, rrd=False)
    return out, r


def test_trajectory_schema_lists_the_file_columns_with_units_and_the_log_rate(run_folder):
    out, r = run_folder
    doc = json.loads((out / "trajectory.csv.schema.json").read_text())
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert doc["x-columns"] == header and list(doc["properties"]) == header
    assert header == [*LOG_COLUMNS, "psi_wrapped"]             # the contract's names and places, unchanged
    assert doc["properties"]["N"]["x-unit"] == "N·m" and doc["properties"]["psi"]["x-unit"] == "rad"
    assert "continuous" in doc["properties"]["psi"]["description"]
    s = r.scenario
    assert doc["x-sample-period-s"] == pytest.approx(s.control_period) and doc["x-physics-step-s"] == s.dt
    assert doc["x-sample-rate-hz"] == pytest.approx(1.0 / s.control_period)
    c = atomic_files.read_csv(out / "trajectory.csv")
    assert np.ptp(c["psi"]) > 2 * np.pi                                       # continuous through the laps
    w = c["psi_wrapped"]
    assert np.all((w > -np.pi) & (w <= np.pi))
    assert np.allclose(np.cos(w), np.cos(c["psi"]), atol=1e-8) and np.allclose(np.sin(w), np.sin(c["psi"]), atol=1e-8)


def test_metrics_schema_has_a_unit_for_every_key(run_folder):
    out, _ = run_folder
    doc = json.loads((out / "metrics.json").read_text())
    schema.metrics_schema(doc, strict=True)                                  # KeyError names an undeclared key
    sch = json.loads((out / "metrics.json.schema.json").read_text())
    assert set(sch["properties"]) == set(doc)
    assert sch["properties"]["rmse"]["properties"]["y_e"]["x-unit"] == "m"
    assert sch["properties"]["control_tv"]["x-unit"] == "N·m"
    assert doc["after_transient"]["from_s"] == 20 and doc["after_transient"]["whole_run"] is False


def test_after_transient_is_marked_when_there_is_no_transient():
    s = load_scenario("circle", ["duration=5", "dt=0.05"])
    (r,) = simulate([s], plant="analytic")
    a = r.metrics["after_transient"]
    assert a["from_s"] == 0 and a["whole_run"] is True and a["rmse"] == r.metrics["rmse"]
