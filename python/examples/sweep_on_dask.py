"""A robustness sweep larger than one machine, on a Dask cluster.

    python sweep_on_dask.py                       # a local cluster of 2 worker processes
    python sweep_on_dask.py tcp://scheduler:8786  # your cluster (each worker: pip install ./python)

A sweep's controllers are independent studies: each one's grid cells and its margin bisections
(delay, jitter, misses) depend on that controller alone, and `slidewire.sweep([c], ...)` is a pure
function call (its runs are deterministic: the same document for the same arguments, seeds
included). So the cluster runs one task per controller and `merge` puts the documents together;
the margins are the in-process sweep's (python/tests/test_examples.py checks it on a local
cluster of two workers). Within a task, the cells of that controller run in parallel on the
worker's cores, as they do in-process. A Python law travels to the workers by pickle
(cloudpickle: a class defined in a script goes by value; one in a module needs that module on the
workers, e.g. `client.upload_file`).
"""

import copy
import sys
import time

from dask.distributed import Client, LocalCluster

import slidewire


class PdGravityLite:
    """A law of your own (PD with a constant gravity guess), defined in this script."""

    name = "pd-lite"

    def step(self, t, q, qdot, q_d, qd_dot, qd_ddot):
        return tuple(300.0 * (q_d[i] - q[i]) + 60.0 * (qd_dot[i] - qdot[i]) + 20.0
                     for i in range(2))


def merge(documents):
    """One `sweep --json` document from the documents of sweeps of disjoint controllers, in the
    order given: their cells (`runs`) and margins one after the other, their run counts summed.
    `sweep.wall_time_s` is the longest task's (the caller knows the wall time of the whole)."""
    merged = copy.deepcopy(documents[0])

    def study(d):  # what must agree: the scenario (parameters aside) and the criterion
        return {k: v for k, v in d["scenario"].items() if k != "parameters"}, d["sweep"]["criterion"]

    for d in documents[1:]:
        if study(d) != study(merged):
            raise ValueError("the documents are not of one study (scenario or criterion differ)")
        merged["runs"] += d["runs"]
        merged["sweep"]["margins"] += d["sweep"]["margins"]
        merged["sweep"]["runs"] += d["sweep"]["runs"]
        merged["sweep"]["wall_time_s"] = max(merged["sweep"]["wall_time_s"], d["sweep"]["wall_time_s"])
    merged["scenario"]["parameters"] = {
        k: v for d in documents for k, v in (d["scenario"]["parameters"] or {}).items()}
    return merged


def sweep_on(client, controllers, **options):
    """`slidewire.sweep(controllers, **options)` with one cluster task per controller."""
    futures = [client.submit(slidewire.sweep, [c], pure=False, **options) for c in controllers]
    return merge(client.gather(futures))


def main(address=None):
    options = dict(delays="0,2,5,10", seeds=2, duration=4.0)
    controllers = ["anfsmc", "fntsmc", "sfsmc", PdGravityLite()]
    cluster = None if address else LocalCluster(n_workers=2, threads_per_worker=1,
                                                processes=True, dashboard_address=None)
    with Client(address or cluster) as client:
        started = time.perf_counter()
        document = sweep_on(client, controllers, **options)
        wall = time.perf_counter() - started
    if cluster is not None:
        cluster.close()
    print(f"{len(document['runs'])} cells, {document['sweep']['runs']} runs on "
          f"{len(controllers)} tasks in {wall:.1f} s")
    for m in document["sweep"]["margins"]:
        print(f"{m['name']:>10}: delay margin {m['delay']['value']} samples, jitter margin "
              f"{m['jitter']['value']}, miss tolerance {m['misses']['value']}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
