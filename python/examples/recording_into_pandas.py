"""A slidewire recording (.rrd) into a pandas table of q, e, s, b̂ and τ, one row per sample.

    python recording_into_pandas.py FILE.rrd [--robot NAME] [--csv OUT.csv]

Needs `pip install "rerun-sdk[datafusion]==0.36.3" pandas` (the Rerun of slidewire's recordings),
not the slidewire package. Rerun 0.36's dataframe API serves the file from a local catalog server
(`rerun.server.Server`, on 127.0.0.1) and reads a dataset view indexed by the `sample` timeline
into pandas (`DatasetEntry.filter_contents(...).reader(index="sample").to_pandas()`); each
recorded entity (docs/recordings.md: `<robot>/joints/q`, `<robot>/controller/b_hat`, …) is a
column of per-sample arrays, split here into one column per joint or estimate. Without
`--robot`, the first robot of the file (a `slidewire compare` recording has one per run).
tests/recording.rs runs this on a recording and checks the table against the run's `--json`.
"""

import argparse

import numpy as np
import pandas as pd
import rerun as rr

# entity under <robot>/ -> the table's columns for its components, in order
SIGNALS = {
    "joints/q": ["q1", "q2"],
    "joints/e": ["e1", "e2"],
    "controller/s": ["s1", "s2"],
    "controller/b_hat": ["b_hat0", "b_hat1", "b_hat2"],
    "joints/tau_applied": ["tau1", "tau2"],
}


def robots(dataset):
    """The robots of a recording: the roots of every `…/joints/q` entity, in schema order."""
    found = []
    for column in dataset.schema().component_columns():
        path = column.entity_path.strip("/")
        if path.endswith("/joints/q") and path.split("/")[0] not in found:
            found.append(path.split("/")[0])
    return found


def table(path, robot=None):
    """The recording at `path` as a DataFrame indexed by sample: t_s and the SIGNALS columns
    (NaN where the run has no such signal, b̂ of a law that is not adaptive)."""
    with rr.server.Server(host="127.0.0.1", datasets={"run": [str(path)]}) as server:
        dataset = server.client().get_dataset("run")
        names = robots(dataset)
        if not names:
            raise SystemExit(f"{path}: no slidewire robot in it (no …/joints/q entity)")
        robot = robot or names[0]
        if robot not in names:
            raise SystemExit(f"{path}: no robot {robot!r}; it has {', '.join(names)}")
        view = dataset.filter_contents([f"/{robot}/{entity}" for entity in SIGNALS])
        raw = view.reader(index="sample").to_pandas()
    raw = raw.sort_values("sample").reset_index(drop=True)
    out = pd.DataFrame({"sample": raw["sample"].astype("int64"),
                        "t_s": raw["sim_time"].dt.total_seconds()})
    for entity, columns in SIGNALS.items():
        name = f"/{robot}/{entity}:Scalars:scalars"
        cells = raw[name] if name in raw else pd.Series([None] * len(raw))
        values = np.array([c if c is not None and len(c) == len(columns)
                           else [np.nan] * len(columns) for c in cells], dtype=float)
        for i, column in enumerate(columns):
            out[column] = values[:, i] if len(values) else []
    return out.set_index("sample")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("rrd")
    p.add_argument("--robot")
    p.add_argument("--csv", help="also write the table as CSV (17 significant digits: floats round-trip exactly)")
    args = p.parse_args()
    t = table(args.rrd, args.robot)
    print(f"{len(t)} samples, {t.index.min()}..{t.index.max()}, t = {t['t_s'].iloc[-1]:.3f} s")
    print(t.iloc[[0, len(t) // 2, -1]].to_string())
    print("mean |e| per joint:", t[["e1", "e2"]].abs().mean().tolist())
    if args.csv:
        t.to_csv(args.csv, float_format="%.17g")


if __name__ == "__main__":
    main()
