"""slidewire's JSON report into pandas: one row per run (or sweep cell), one column per metric.

    python python/examples/report_into_pandas.py [REPORT.json]

Without an argument it makes a small sweep first (slidewire.sweep, json=...). Any command's
--json has the same shape (docs/json-reports.md), so this reads `slidewire compare --json` or
`slidewire plant --json` output too.
"""

import json
import sys
import tempfile

import pandas as pd

import slidewire


def runs_table(document):
    """The `runs` of a report as a DataFrame: per-joint pairs split into `_1`/`_2` columns,
    a sweep cell's keys (delay, loss, verdict) flattened beside them."""
    rows = []
    for run in document["runs"]:
        row = {"name": run["name"], "controller": run["controller"], "samples": run["samples"]}
        for key in ("iae", "eci", "aice", "max_abs_tau", "settling_time", "max_abs_e_after_2s"):
            row[f"{key}_1"], row[f"{key}_2"] = run[key]
        for key, value in (run.get("cell") or {}).items():
            row[f"cell_{key}"] = value
        rows.append(row)
    return pd.DataFrame(rows)


if len(sys.argv) > 1:
    with open(sys.argv[1]) as f:
        document = json.load(f)
else:
    path = tempfile.mktemp(suffix=".json")
    slidewire.sweep(["anfsmc", "fntsmc"], delays="0,5,40", duration=3.0, margins=False, json=path)
    with open(path) as f:
        document = json.load(f)

table = runs_table(document)
print(f"{document['command']}: {len(table)} runs")
columns = [c for c in ("controller", "cell_delay_samples", "cell_verdict", "iae_1", "iae_2")
           if c in table]
print(table[columns].to_string(index=False))
if "cell_verdict" in table:
    print(table.groupby("controller")["cell_bounded"].mean().to_frame("share bounded").to_string())
