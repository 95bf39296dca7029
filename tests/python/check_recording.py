"""Reads a slidewire .rrd with Rerun's own Python reader and prints what it holds, as JSON.

    python check_recording.py FILE.rrd ROBOT [ROBOT...]

For each robot: rows, first/last and distinct sample indices per entity, the metrics the
recorded signals imply (IAE from joints/e, ECI and AICE from joints/tau_applied, per joint,
ordered by sample), and the recording properties of its agents. Uses `RrdReader.stream()`, which also reads
files cut short by a kill (no footer).
"""

import collections
import json
import sys

import numpy as np
from rerun.experimental import RrdReader


def first(value):
    """A property cell is a list of one value (or a numpy array): its element, as text."""
    try:
        return str(list(value)[0])
    except (TypeError, IndexError):
        return str(value)


def main():
    path, robots = sys.argv[1], sys.argv[2:]
    reader = RrdReader(path)
    store = reader.stream().collect()
    rows = collections.Counter()
    samples = collections.defaultdict(list)
    values = collections.defaultdict(list)
    static_entities = set()
    for chunk in store.stream():
        entity = chunk.entity_path
        if chunk.is_static:
            static_entities.add(entity)
            continue
        rows[entity] += chunk.num_rows
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if "sample" in names:
            samples[entity].extend(batch.column("sample").to_pylist())
        scalar_cols = [n for n in names if n.endswith("Scalars:scalars")]
        if scalar_cols and "sample" in names:
            for k, v in zip(batch.column("sample").to_pylist(), batch.column(scalar_cols[0]).to_pylist()):
                values[entity].append((k, v))

    def series(entity, index):
        pairs = sorted(values.get(entity, []), key=lambda p: p[0])
        return np.array([v[index] for _, v in pairs], dtype=float)

    out = {
        "entities": {},
        "robots": {},
        "static": sorted(static_entities),
        "blueprints": len(reader.blueprints()),
    }
    for entity, n in rows.items():
        ks = samples.get(entity, [])
        distinct = sorted(set(ks))
        missing = sorted(set(range(distinct[0], distinct[-1] + 1)) - set(distinct)) if distinct else []
        out["entities"][entity] = {
            "rows": n,
            "first_sample": distinct[0] if distinct else None,
            "last_sample": distinct[-1] if distinct else None,
            "distinct_samples": len(distinct),
            "missing_samples": missing[:20],
        }
    for robot in robots:
        metrics = {"iae": [], "eci": [], "aice": []}
        for j in (1, 2):
            e = series(f"/{robot}/joints/e", j - 1)
            tau = series(f"/{robot}/joints/tau_applied", j - 1)
            n = len(tau)
            metrics["iae"].append(float(np.abs(e).sum() / len(e)) if len(e) else None)
            metrics["eci"].append(float(np.abs(tau).sum() / n) if n else None)
            metrics["aice"].append(float(np.abs(np.diff(tau)).sum() / n) if n else None)
        props = {}
        for agent in ("plant", "controller"):
            entity = f"/__properties/{robot}/{agent}"
            try:
                df = store.reader(index=None, contents=entity).to_pandas()
                props[agent] = {c.split(":")[-1]: first(df[c].iloc[0]) for c in df.columns if c.startswith("property:")}
            except Exception as exc:  # the entity is missing
                props[agent] = {"error": str(exc)}
        out["robots"][robot] = {"metrics": metrics, "properties": props}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
