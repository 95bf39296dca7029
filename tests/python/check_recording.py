"""Reads a slidewire .rrd with Rerun's own Python reader and prints what it holds, as JSON.

    python check_recording.py FILE.rrd ROBOT [ROBOT...]

For each robot: rows, first/last and distinct sample indices per entity, the metrics the
recorded signals imply (IAE from joints/e, ECI and AICE from joints/tau_applied, per joint,
ordered by sample), the recording properties of its agents and the texts of its events. Uses `RrdReader.stream()`, which also reads
files cut short by a kill (no footer). Also: the points of every static `…/surface` line strip
(the phase planes' s = 0), and for each blueprint in the file its views with their name,
class, origin and properties (`bounds` of a 2D view, `y_range` of a time series, `history`: a visible time
range from the start to the cursor).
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


def views_of(reader, blueprint):
    """The views of one blueprint: name, class, origin and properties of each."""
    names, props = {}, collections.defaultdict(dict)
    for chunk in reader.stream(store=blueprint).collect().stream():
        parts = chunk.entity_path.strip("/").split("/")
        if parts[0] != "view":
            continue
        batch = chunk.to_record_batch()
        cols = {n: batch.column(n).to_pylist()[-1] for n in batch.schema.names if ":" in n}
        view = parts[1]
        if len(parts) == 2:
            names[view] = (
                cols.get("ViewBlueprint:display_name"),
                cols.get("ViewBlueprint:class_identifier"),
                cols.get("ViewBlueprint:space_origin"),
            )
        elif parts[2] == "VisualBounds2D":
            r = cols["VisualBounds2D:range"][0]
            props[view]["bounds"] = [r["x_range"], r["y_range"]]
        elif parts[2] == "ScalarAxis" and cols.get("ScalarAxis:range"):
            props[view]["y_range"] = cols["ScalarAxis:range"][0]
        elif parts[2] == "VisibleTimeRanges":
            ranges = cols["VisibleTimeRanges:ranges"]
            props[view]["history"] = all(r["range"]["start"] is None and r["range"]["end"] == 0 for r in ranges)
    return [
        {"name": first(name), "class": first(cls), "origin": first(origin), **props[view]}
        for view, (name, cls, origin) in names.items()
    ]


def main():
    path, robots = sys.argv[1], sys.argv[2:]
    reader = RrdReader(path)
    store = reader.stream().collect()
    rows = collections.Counter()
    samples = collections.defaultdict(list)
    values = collections.defaultdict(list)
    texts = collections.defaultdict(list)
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
        for n in names:
            if n.endswith("TextLog:text"):
                texts[entity].extend(first(t) for t in batch.column(n).to_pylist() if t is not None)
        scalar_cols = [n for n in names if n.endswith("Scalars:scalars")]
        if scalar_cols and "sample" in names:
            for k, v in zip(batch.column("sample").to_pylist(), batch.column(scalar_cols[0]).to_pylist()):
                values[entity].append((k, v))

    surfaces = {}
    for entity in static_entities:
        if entity.endswith("/surface"):
            df = store.reader(index=None, contents=entity).to_pandas()
            cols = [c for c in df.columns if c.endswith("LineStrips2D:strips")]
            if not cols:
                # Cleared: the controller's law has no sliding surface to draw.
                surfaces[entity] = None
                continue
            strips = df[cols[0]].iloc[0]
            surfaces[entity] = [[float(x), float(y)] for x, y in list(strips)[0]]

    def series(entity, index):
        pairs = sorted(values.get(entity, []), key=lambda p: p[0])
        return np.array([v[index] for _, v in pairs], dtype=float)

    out = {
        "entities": {},
        "robots": {},
        "static": sorted(static_entities),
        "blueprints": len(reader.blueprints()),
        "surfaces": surfaces,
        "layouts": [views_of(reader, bp) for bp in reader.blueprints()],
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
        out["robots"][robot] = {"metrics": metrics, "properties": props, "events": texts.get(f"/{robot}/events", [])}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
