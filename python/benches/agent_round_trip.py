"""The Python controller agent's round trip against the Rust controller's, in one run.

    python python/benches/agent_round_trip.py SLIDEWIRE_BIN PD_GRAVITY_BIN [ROUNDS]

A lockstep `slidewire plant` (10 s of the paper scenario, 10 000 samples) answered over Zenoh on
loopback by PD + gravity compensation, alternately (ROUNDS times each, default 3):

- in Rust: examples/pd-gravity's `pd-gravity controller -c pd-gravity` (the Rust agent, its
  default `--wait callback`);
- in Python: `python -m slidewire.controller --law laws:PdGravity` (tests/laws.py, the same law).

Prints, per run, the plant's own figures from its `--json` (`network.rtt_us` p50 and p99, the
round trip the plant measures per step with the controller's own time subtracted, and
`steps_per_s`), then the medians and the Python/Rust ratios. Between the rounds, the reference of
what zenoh-python itself costs: a raw ping-pong of 64-byte messages between two Python processes
(the same publisher settings as the agents': express, real-time priority, drop when congested;
3000 round trips, the pinging side timed with `perf_counter_ns`).
"""

import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile

TESTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def one_run(plant_bin, controller_cmd):
    port = free_port()
    with tempfile.TemporaryDirectory() as d:
        report = os.path.join(d, "plant.json")
        plant = subprocess.Popen(
            [plant_bin, "plant", "--listen", f"tcp/127.0.0.1:{port}", "--json", report,
             "--wait-for-controller", "60s"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        ctl = subprocess.Popen(controller_cmd + ["--connect", f"tcp/127.0.0.1:{port}"], cwd=TESTS,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        for p, name in ((ctl, "controller"), (plant, "plant")):
            _, err = p.communicate(timeout=600)
            if p.returncode != 0:
                sys.exit(f"{name} failed:\n{err.decode(errors='replace')}")
        with open(report) as f:
            net = json.load(f)["network"]
    return net["rtt_us"]["p50_us"], net["rtt_us"]["p99_us"], net["steps_per_s"]


def raw(role, port):
    """One side of the raw zenoh-python ping-pong (run as `--raw ping|pong PORT`)."""
    import threading
    import time

    import zenoh

    conf = zenoh.Config()
    mine = "listen" if role == "pong" else "connect"
    conf.insert_json5(f"{mine}/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
    if role == "ping":
        conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    s = zenoh.open(conf)
    kw = dict(congestion_control=zenoh.CongestionControl.DROP, priority=zenoh.Priority.REAL_TIME,
              express=True)
    out, inbox = ("pp/pong", "pp/ping") if role == "pong" else ("pp/ping", "pp/pong")
    pub = s.declare_publisher(out, **kw)
    got = threading.Event()
    if role == "pong":
        s.declare_subscriber(inbox, lambda smp: pub.put(smp.payload.to_bytes()))
        print("ready", flush=True)
        sys.stdin.read()  # until the bench closes it
        return
    s.declare_subscriber(inbox, lambda smp: got.set())
    deadline = time.monotonic() + 30
    while not getattr(pub.matching_status, "matching", pub.matching_status):
        if time.monotonic() > deadline:
            sys.exit("no pong")
        time.sleep(0.01)
    rtts = []
    for i in range(3100):
        got.clear()
        t = time.perf_counter_ns()
        pub.put(b"x" * 64)
        if not got.wait(1.0):
            continue
        if i >= 100:  # warm-up
            rtts.append((time.perf_counter_ns() - t) / 1e3)
    rtts.sort()
    print(json.dumps([rtts[len(rtts) // 2], rtts[int(len(rtts) * 0.99)]]))


def raw_round():
    port = free_port()
    pong = subprocess.Popen([sys.executable, __file__, "--raw", "pong", str(port)],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    pong.stdout.readline()
    ping = subprocess.run([sys.executable, __file__, "--raw", "ping", str(port)],
                          capture_output=True, text=True, timeout=120)
    pong.communicate("", timeout=30)
    if ping.returncode != 0:
        sys.exit(f"raw ping failed:\n{ping.stderr}")
    return json.loads(ping.stdout)


def main():
    if len(sys.argv) == 4 and sys.argv[1] == "--raw":
        return raw(sys.argv[2], sys.argv[3])
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    slidewire_bin, pd_gravity_bin = sys.argv[1], sys.argv[2]
    rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    commands = {
        "rust": [pd_gravity_bin, "controller", "-c", "pd-gravity"],
        "python": [sys.executable, "-m", "slidewire.controller", "--law", "laws:PdGravity"],
    }
    rows = {k: [] for k in commands}
    raws = []
    for i in range(rounds):
        raws.append(raw_round())
        print(f"round {i + 1} raw zenoh-python ping-pong: rtt p50 {raws[-1][0]:7.1f} µs, "
              f"p99 {raws[-1][1]:7.1f} µs", flush=True)
        for name, cmd in commands.items():
            r = one_run(slidewire_bin, cmd)  # the same plant for both
            rows[name].append(r)
            print(f"round {i + 1} {name:6}: rtt p50 {r[0]:7.1f} µs, p99 {r[1]:7.1f} µs, "
                  f"{r[2]:7.0f} steps/s", flush=True)
    med = {k: [statistics.median(x[j] for x in v) for j in range(3)] for k, v in rows.items()}
    print()
    print("| controller | rtt p50 (µs) | rtt p99 (µs) | steps/s |")
    print("|---|---|---|---|")
    for name, (p50, p99, rate) in med.items():
        print(f"| {name} | {p50:.1f} | {p99:.1f} | {rate:.0f} |")
    py, rs = med["python"], med["rust"]
    print(f"| python / rust | {py[0] / rs[0]:.2f}× | {py[1] / rs[1]:.2f}× | {py[2] / rs[2]:.2f}× |")
    print(f"| raw zenoh-python ping-pong (Python both ends) | "
          f"{statistics.median(r[0] for r in raws):.1f} | "
          f"{statistics.median(r[1] for r in raws):.1f} | |")


if __name__ == "__main__":
    main()
