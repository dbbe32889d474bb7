"""pytest suite of the Python package, run by .ci/run on the built wheel.

The scenarios come from the repository (GANTRY_REPO, default: three levels up from here).
With GANTRY_BIN set to the `gantry` command, the log is also compared with the log.csv the
command writes for the same scenario.
"""

import csv
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import gantry

REPO = Path(os.environ.get("GANTRY_REPO", Path(__file__).resolve().parents[3]))
S1_ARSCR = REPO / "scenarios" / "paper" / "s1-arscr.toml"
DURATION_S = 1.0


def read_csv(path):
    """Columns of a CSV log by the names in its header."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    cols = {name: np.array([float(r[j]) for r in body]) for j, name in enumerate(header)}
    return header, cols


def assert_log_equals_csv(run, path):
    header, cols = read_csv(path)
    assert header == run.columns
    for name in header:
        got = run.log[name]
        assert got.dtype == np.float64
        assert np.array_equal(got, cols[name], equal_nan=True), name


@pytest.fixture(scope="module")
def s1_run():
    return gantry.run_scenario(S1_ARSCR, duration_s=DURATION_S)


def test_log_arrays_equal_the_csv_log(s1_run, tmp_path):
    assert s1_run.controller == "ARSCR"
    assert s1_run.divergence is None
    n = round(DURATION_S / 5e-4) + 1
    assert all(len(v) == n for v in s1_run.log.values())
    path = tmp_path / "log.csv"
    s1_run.write_csv(path)
    assert_log_equals_csv(s1_run, path)


@pytest.mark.skipif("GANTRY_BIN" not in os.environ, reason="needs the gantry command")
def test_log_arrays_equal_the_commands_log_csv(s1_run, tmp_path):
    out = tmp_path / "out"
    subprocess.run(
        [os.environ["GANTRY_BIN"], "run", str(S1_ARSCR), "--out", str(out), "--quiet",
         "--duration", str(DURATION_S)],
        check=True,
    )
    assert_log_equals_csv(s1_run, out / "log.csv")


def test_metrics_are_those_of_the_log(s1_run):
    m = s1_run.metrics()["whole"]
    es = s1_run.log["e_s_m"]
    assert m["e_s_max_abs_m"] == pytest.approx(np.max(np.abs(es)), rel=1e-12)
    assert m["e_s_rms_m"] == pytest.approx(math.sqrt(np.mean(es * es)), rel=1e-9)
    assert 0.0 < m["e_x_rms_m"] < 1e-3


def test_pandas_frame_has_the_csv_columns(s1_run):
    pd = pytest.importorskip("pandas")
    df = s1_run.to_pandas()
    assert list(df.columns) == s1_run.columns
    assert np.array_equal(df["u1_n"].to_numpy(), s1_run.log["u1_n"])


def test_bad_scenario_raises_scenario_error_naming_file_and_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('duration_s = -1.0\nreference.kind = "s1"\n')
    with pytest.raises(gantry.ScenarioError) as e:
        gantry.load_scenario(str(bad))
    assert "bad.toml" in str(e.value) and "duration_s" in str(e.value)
    assert isinstance(e.value, gantry.GantryError)
    with pytest.raises(gantry.GantryError):
        gantry.load_scenario(str(tmp_path / "missing.toml"))


def test_paper_experiment_runs_all_eight(tmp_path):
    runs, table = gantry.run_paper(REPO / "scenarios" / "paper", duration_s=0.2)
    assert len(runs) == 8
    assert {r.controller for r in runs.values()} == {"PD", "CCC", "RSCR", "ARSCR"}
    lines = table.strip().splitlines()
    assert len(lines) == 1 + 8


def test_step_by_step_loop_with_lifecycle():
    c = gantry.Controller("arscr", bumpless_tau_s=0.0)
    enc = gantry.Encoder(1e-6, 5e-4, 500.0)
    assert c.state == "inactive"
    assert c.step(0.0, 5e-4, (0.0, 0.0), (0.0, 0.0), 0.0, 0.0, 0.0) == (0.0, 0.0, "inactive")
    x, v = enc.measure((0, 0), 5e-4)
    c.activate(x, v)
    assert c.state == "active"
    with pytest.raises(gantry.LifecycleError):
        c.activate(x, v)
    # A moving reference: the controller pushes toward it.
    u1, u2, st = c.step(0.0, 5e-4, x, v, 1e-4, 0.0, 0.0)
    assert st == "ok" and u1 > 0 and u2 > 0
    # Skew beyond 2 mm faults; nothing is commanded after it.
    _, _, st = c.step(5e-4, 5e-4, (0.0, 3e-3), (0.0, 0.0), 0.0, 0.0, 0.0)
    assert st == "fault_skew" and c.state == "fault_skew"
    assert c.step(1e-3, 5e-4, x, v, 1e-4, 0.0, 0.0) == (0.0, 0.0, "fault_skew")
    c.deactivate()
    assert c.state == "inactive"
    assert len(c.xi_hat) == 9
    with pytest.raises(gantry.ParameterError):
        gantry.Controller("pid")
    with pytest.raises(gantry.ParameterError):
        gantry.Encoder(resolution_m=0.0)
