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
