"""slidewire.sweep: the CLI's sweep, and Python laws in it."""

import json
import os
import subprocess

import pytest

import slidewire
from laws import PdGravity


def without_wall_time(document):
    document = dict(document, sweep=dict(document["sweep"]))
    document["sweep"].pop("wall_time_s")
    return document


def test_a_sweep_of_paper_laws_is_the_clis(tmp_path):
    binary = os.environ.get("SLIDEWIRE_BIN")
    if not binary:
        pytest.skip("SLIDEWIRE_BIN is not set (the suite sets it)")
    out = tmp_path / "cli.json"
    subprocess.run([binary, "sweep", "--controllers", "anfsmc,fntsmc", "--delays", "0,5,40",
                    "--loss", "0,0.2", "--seeds", "2", "--duration", "3", "--json", str(out)],
                   check=True, capture_output=True)
    ours = slidewire.sweep(["anfsmc", "fntsmc"], delays="0,5,40", losses="0,0.2", seeds=2,
                           duration=3.0)
    assert without_wall_time(ours) == without_wall_time(json.loads(out.read_text()))
    assert len(ours["runs"]) == 2 * 3 * (1 + 2)  # controllers × delays × (no loss + 2 seeds)


def test_a_python_law_gets_its_cells_and_margins():
    doc = slidewire.sweep([PdGravity(), "anfsmc"], delays="0,2,200", duration=3.0)
    cells = [r for r in doc["runs"] if r["controller"] == "py-pd-gravity"]
    assert [c["cell"]["delay_samples"] for c in cells] == [0, 2, 200]
    assert cells[0]["cell"]["verdict"] == "bounded", cells[0]["cell"]
    assert cells[2]["cell"]["verdict"] != "bounded", cells[2]["cell"]
    margins = {m["controller"]: m for m in doc["sweep"]["margins"]}
    delay = margins["py-pd-gravity"]["delay"]
    # Bounded at 2 samples and not at 200: the margin lies between.
    assert delay["value"] is not None and 2 <= delay["value"] < 200, delay
    # The same sweep again: the same verdicts and margins (each cell its own copy of the law).
    again = slidewire.sweep([PdGravity(), "anfsmc"], delays="0,2,200", duration=3.0)
    assert without_wall_time(again) == without_wall_time(doc)


def test_bad_sweep_options_say_which():
    with pytest.raises(ValueError, match="losses"):
        slidewire.sweep(["anfsmc"], losses="2")
    with pytest.raises(ValueError, match="seeds"):
        slidewire.sweep(["anfsmc"], seeds=0)
