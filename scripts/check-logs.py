#!/usr/bin/env python3
"""Reads gantry's run logs with pandas and checks them against docs/LOGS.md: every column is
documented, in the documented order, none is NaN throughout, time increases by Ts. Parquet logs
are read with pyarrow (and pandas through it); each column's unit in their metadata
(`gantry.unit.<column>`) must be the documented one. A CSV and a Parquet log of the same name
(file stem) given together must hold the same numbers.

Usage: scripts/check-logs.py LOG.csv|LOG.parquet [...]   (exit code 1 on a failed check)
"""
import pathlib
import re
import sys

import pandas as pd

DOC = pathlib.Path(__file__).resolve().parent.parent / "docs" / "LOGS.md"


def documented():
    """(name, unit) of every column, in order, from the table of docs/LOGS.md."""
    rows = re.findall(r"^\| \d+ \| `([^`]+)` \| ([^|]+) \|", DOC.read_text(), re.M)
    return [(n, u.strip()) for n, u in rows]


def read(path, units):
    """The log as a DataFrame; for Parquet, also checks the unit metadata against `units`."""
    if not str(path).endswith(".parquet"):
        return pd.read_csv(path), None
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    meta = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}
    wrong = [(c, meta.get(f"gantry.unit.{c}"), units.get(c)) for c in table.column_names
             if meta.get(f"gantry.unit.{c}") != units.get(c)]
    if wrong:
        return None, f"{path}: unit metadata differs from docs/LOGS.md (column, file, doc): {wrong}"
    return pd.read_parquet(path), None


def same_bits(a, b):
    """Every value of `a` and `b` the same f64, bit for bit (NaN equal to NaN; a CSV column of
    integers is read as int64 by pandas, so both are compared as float64)."""
    import numpy as np

    for c in a.columns:
        x, y = a[c].to_numpy(dtype="float64"), b[c].to_numpy(dtype="float64")
        if not ((x.view("int64") == y.view("int64")) | (np.isnan(x) & np.isnan(y))).all():
            return False
    return True


def check(path, cols):
    order = [n for n, _ in cols]
    log, err = read(path, dict(cols))
    if err:
        return err
    bad = [c for c in log.columns if c not in order]
    if bad:
        return f"{path}: columns not in docs/LOGS.md: {bad}"
    idx = [order.index(c) for c in log.columns]
    if idx != sorted(idx):
        return f"{path}: columns out of the documented order"
    empty = [c for c in log.columns if log[c].isna().all()]
    if empty:
        return f"{path}: columns NaN throughout: {empty}"
    dt = log["t_s"].diff().dropna()
    if len(dt) and not ((dt > 0).all() and (dt.max() - dt.min()) < 1e-9):
        return f"{path}: t_s does not increase by a constant step"
    units = dict(cols)
    print(f"{path}: {len(log)} rows, {len(log.columns)} columns, "
          f"t_s {units['t_s']}, u1_n {units['u1_n']}: ok")
    return None


def main():
    cols = documented()
    if len(cols) != 39:
        sys.exit(f"docs/LOGS.md: expected 39 columns in the table, found {len(cols)}")
    errors = [e for e in (check(p, cols) for p in sys.argv[1:]) if e]
    csvs = {pathlib.Path(p).stem: p for p in sys.argv[1:] if p.endswith(".csv")}
    for p in sys.argv[1:]:
        twin = csvs.get(pathlib.Path(p).stem)
        if p.endswith(".parquet") and twin:
            a, b = pd.read_csv(twin), pd.read_parquet(p)
            if not (list(a.columns) == list(b.columns) and same_bits(a, b)):
                errors.append(f"{p}: not the same numbers as {twin}")
            else:
                print(f"{p}: the same {a.size} numbers as {twin}")
    for e in errors:
        print(e, file=sys.stderr)
    sys.exit(1 if errors or len(sys.argv) < 2 else 0)


if __name__ == "__main__":
    main()
