"""The examples of python/examples run as written and print what they promise."""

import os
import subprocess
import sys

import pytest

EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "examples")


def run(name, *args):
    out = subprocess.run([sys.executable, os.path.join(EXAMPLES, name), *args],
                         check=True, capture_output=True, text=True)
    return out.stdout


def test_compare_with_anfsmc():
    out = run("compare_with_anfsmc.py")
    assert "ANFSMC-AS (paper, Rust)" in out and "PD+G (yours, Python)" in out
    assert "lower IAE on joint 1:" in out


def test_report_into_pandas():
    pytest.importorskip("pandas", reason="pip install pandas (.ci/run installs it)")
    out = run("report_into_pandas.py")
    assert out.startswith("sweep: 6 runs"), out
    assert "share bounded" in out


def test_a_sweep_on_a_dask_cluster_of_two_workers_has_the_in_process_margins():
    pytest.importorskip("dask.distributed", reason="pip install distributed (.ci/run installs it)")
    from dask.distributed import Client, LocalCluster

    sys.path.insert(0, EXAMPLES)
    from sweep_on_dask import PdGravityLite, sweep_on

    import slidewire

    options = dict(delays="0,2,5", seeds=2, duration=3.0)
    controllers = ["anfsmc", "fntsmc", PdGravityLite()]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        spread = sweep_on(client, controllers, **options)
        ran_on = set(client.run(os.getpid).values())
    here = slidewire.sweep(controllers, **options)
    assert len(ran_on) == 2 and os.getpid() not in ran_on
    assert spread["sweep"]["margins"] == here["sweep"]["margins"]
    assert spread["runs"] == here["runs"]
    assert spread["sweep"]["runs"] == here["sweep"]["runs"]


def test_sweep_on_dask_runs_as_written():
    pytest.importorskip("dask.distributed", reason="pip install distributed (.ci/run installs it)")
    out = run("sweep_on_dask.py")
    assert "cells" in out and "on 4 tasks" in out and "pd_lite: delay margin" in out, out
