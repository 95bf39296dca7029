"""A law of your own against the paper's ANFSMC-AS, notebook style: same scenario, same actuator.

    python python/examples/compare_with_anfsmc.py

Prints the paper's metrics (eqs. 89–91) of both and where each one's tracking error settles.
"""

import os
import sys

import numpy as np

import slidewire

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from laws import PdGravity  # noqa: E402  (PD + gravity compensation, written in Python)

LIMIT_NM = 50.0  # the paper's actuator of Section 4.4

runs = {
    "ANFSMC-AS (paper, Rust)": slidewire.simulate("anfsmc-as", saturation=LIMIT_NM),
    "PD+G (yours, Python)": slidewire.simulate(PdGravity(), saturation=LIMIT_NM),
}

print(f"{'run':26} {'IAE q1':>9} {'IAE q2':>9} {'AICE q1':>9} {'max|e| after 2 s':>17} {'saturated':>9}")
for name, run in runs.items():
    r = run.report
    after = run.t >= 2.0
    worst = np.abs(run.e[after]).max()
    saturated = np.mean(np.abs(run.tau_cmd) > LIMIT_NM)  # share of joint-samples at the limit
    print(f"{name:26} {r['iae'][0]:9.4f} {r['iae'][1]:9.4f} {r['aice'][0]:9.2f} "
          f"{worst:17.2e} {saturated:9.1%}")

paper, mine = runs.values()
better = "ANFSMC-AS" if paper.report["iae"][0] < mine.report["iae"][0] else "PD+G"
print(f"lower IAE on joint 1: {better}")
