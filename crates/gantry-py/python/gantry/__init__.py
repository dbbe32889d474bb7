"""gantry: simulate and control H-type (dual-drive) gantry stages from Python.

Every quantity is SI; log columns carry the names of the CSV log's header.

>>> import gantry
>>> run = gantry.run_scenario("scenarios/paper/s1-arscr.toml", duration_s=1.0)
>>> run.log["e_s_m"].shape            # numpy arrays, one per log column
>>> run.metrics()["whole"]["e_s_rms_m"]
>>> df = run.to_pandas()            # when pandas is installed

Errors derive from :class:`GantryError`: :class:`ScenarioError` (file, field and value in the
message), :class:`ParameterError`, :class:`LifecycleError`, :class:`OutputError`.
"""

from __future__ import annotations

import os
from typing import Dict, List, Optional

import numpy as np

from ._gantry import (
    Controller,
    Encoder,
    GantryError,
    LifecycleError,
    OutputError,
    ParameterError,
    RawRun,
    Scenario,
    ScenarioError,
    load_scenario,
    results_table,
)

__all__ = [
    "Controller",
    "Encoder",
    "GantryError",
    "LifecycleError",
    "OutputError",
    "ParameterError",
    "Run",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "run",
    "run_scenario",
    "run_paper",
]


class Run:
    """One simulation run: the log as numpy arrays, metrics, divergence."""

    def __init__(self, raw: RawRun) -> None:
        self._raw = raw
        self.log: Dict[str, np.ndarray] = {
            name: np.frombuffer(raw.column_bytes(name), dtype="<f8") for name in raw.columns
        }

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self._raw.name

    @property
    def controller(self) -> str:
        """The controller's short name, e.g. ``"ARSCR"``."""
        return self._raw.controller

    @property
    def columns(self) -> List[str]:
        """Log column names, in the CSV header's order."""
        return list(self._raw.columns)

    @property
    def divergence(self) -> Optional[str]:
        """What diverged and when, or None for a complete run."""
        return self._raw.divergence

    def metrics(self) -> dict:
        """The table metrics: ``{"whole": {...}, "steady": {...}, "steady_window_s": (t0, t1)}``."""
        return self._raw.metrics()

    def write_csv(self, path: "os.PathLike[str] | str") -> None:
        """Writes the log as CSV with the writer the ``gantry`` command uses for log.csv."""
        self._raw.write_csv(os.fspath(path))

    def to_pandas(self):
        """The log as a pandas DataFrame (columns named as the CSV header). Needs pandas."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Run.to_pandas needs pandas: pip install pandas") from e
        return pd.DataFrame({k: self.log[k] for k in self.columns})

    def __repr__(self) -> str:
        return f"Run(name={self.name!r}, controller={self.controller!r}, samples={self._raw.n_samples})"


def run(scenario: Scenario) -> Run:
    """Runs a loaded scenario."""
    return Run(scenario.run())


def run_scenario(path: "os.PathLike[str] | str", duration_s: Optional[float] = None) -> Run:
    """Loads and runs a scenario file; ``duration_s`` overrides its duration (s)."""
    return run(load_scenario(os.fspath(path), duration_s))


def run_paper(
    directory: "os.PathLike[str] | str" = "scenarios/paper", duration_s: Optional[float] = None
):
    """Runs the paper's experiment: every ``*.toml`` in ``directory`` (S1/S2 × PD, CCC, RSCR,
    ARSCR). Returns ``(runs, table_csv)``: a dict name → :class:`Run` and the results table as
    CSV text (the one ``gantry paper`` writes)."""
    d = os.fspath(directory)
    files = sorted(f for f in os.listdir(d) if f.endswith(".toml"))
    if not files:
        raise ScenarioError(f"{d}: no scenario files (*.toml)")
    runs = {}
    raws = []
    for f in files:
        raw = load_scenario(os.path.join(d, f), duration_s).run()
        raws.append(raw)
        runs[raw.name] = Run(raw)
    return runs, results_table(raws)
