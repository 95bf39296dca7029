"""What a law written in Python costs per control step, against the same law in Rust.

    python python/benches/law_overhead.py [PD_GRAVITY_BIN]

PD + gravity compensation (tests/laws.py's PdGravity) through slidewire.simulate, against
examples/pd-gravity's Rust law through `pd-gravity simulate` (its printed loop time), the paper
scenario (10 000 samples, 4 RK4 sub-steps each), alternating, 7 rounds; medians. Also the
binding alone: a Python law that returns a constant (the call, the tuples, the extraction).
"""

import os
import re
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))

import slidewire  # noqa: E402
from laws import PdGravity  # noqa: E402


class Constant:
    name = "constant"

    def step(self, t, q, qdot, q_d, qd_dot, qd_ddot):
        return (0.0, 0.0)


def timed(law):
    started = time.perf_counter()
    run = slidewire.simulate(law)
    return (time.perf_counter() - started) / run.samples


def rust_step(binary):
    out = subprocess.run([binary, "simulate", "-c", "pd-gravity"], check=True,
                         capture_output=True, text=True).stdout
    m = re.search(r"(\d+) samples in ([0-9.]+) ms", out)
    return float(m.group(2)) * 1e-3 / int(m.group(1))


def main():
    binary = sys.argv[1] if len(sys.argv) > 1 else os.environ.get("PD_GRAVITY_BIN")
    rows = {"python pd-gravity": [], "python constant": [], "rust nfsmc (in-process)": []}
    if binary:
        rows["rust pd-gravity (CLI loop)"] = []
    for _ in range(7):
        rows["python pd-gravity"].append(timed(PdGravity()))
        rows["python constant"].append(timed(Constant()))
        rows["rust nfsmc (in-process)"].append(timed("nfsmc"))
        if binary:
            rows["rust pd-gravity (CLI loop)"].append(rust_step(binary))
    med = {k: statistics.median(v) * 1e6 for k, v in rows.items()}
    for k, v in med.items():
        print(f"{k:28} {v:7.2f} µs/step (median of 7; min {min(rows[k]) * 1e6:.2f})")
    if binary:
        print(f"overhead of the Python law: "
              f"{med['python pd-gravity'] - med['rust pd-gravity (CLI loop)']:.2f} µs/step")


if __name__ == "__main__":
    main()
