#!/usr/bin/env bash
# One run of the UDP experiment (see README.md here): plant and controller peer to peer over
# zenoh's `udp/` link, through lossy_relay.py, which drops each datagram with probability P.
#
#   run.sh lockstep|realtime P SEED [DURATION_S]
#
# SLIDEWIRE: a slidewire binary built with `cargo build --release --features udp` (default:
# target/release/slidewire). Output files go to $OUT (default: ./udp-runs), named MODE-P-SEED.
set -euo pipefail
mode=$1 p=$2 seed=$3 duration=${4:-5}
here=$(cd "$(dirname "$0")" && pwd)
sw=${SLIDEWIRE:-target/release/slidewire}
out=${OUT:-udp-runs}
mkdir -p "$out"
tag="$out/$mode-$p-$seed"
rm -f "$tag.json" "$tag.csv" "$tag"-*.log
export RUST_LOG=${RUST_LOG:-info,zenoh=warn}
# Ports: the plant listens on $base, the relay on $base+1.
base=${PORT:-7466}

python3 "$here/lossy_relay.py" $((base + 1)) "$base" "$p" "$seed" >"$tag-relay.log" 2>&1 &
relay=$!
trap 'kill $relay 2>/dev/null || true' EXIT
sleep 0.3

plant_mode=()
[ "$mode" = realtime ] && plant_mode=(--realtime)
"$sw" plant --mode peer --listen "udp/127.0.0.1:$base" "${plant_mode[@]}" --duration "$duration" \
    --wait-for-controller 30s --trace "$tag.csv" --json "$tag.json" >"$tag-plant.log" 2>&1 &
plant=$!
timeout 120 "$sw" controller --mode peer --connect "udp/127.0.0.1:$((base + 1))" -c anfsmc \
    >"$tag-controller.log" 2>&1 &
controller=$!
plant_rc=0 controller_rc=0
wait $plant || plant_rc=$?
wait $controller || controller_rc=$?
kill -TERM $relay 2>/dev/null || true
wait $relay 2>/dev/null || true

summary=$(python3 - "$tag.json" <<'PY' || true
import json, sys
try:
    j = json.load(open(sys.argv[1]))
except OSError:
    print("no report"); sys.exit()
n, r = j["network"], j["runs"][0]
e = [x for x in r.get("max_abs_e_after_2s") or [] if x is not None]
print(f"received {n['messages_received']}, missed {n['commands_missed']}, lockstep timeouts "
      f"{n['timeouts']}, safe-torque periods {n['safe_torque_periods']}, rtt p50 "
      f"{n['rtt_us']['p50_us']:.0f} us, IAE {r['iae'][0]:.4f}/{r['iae'][1]:.4f}"
      + (f", max|e| after 2 s {max(e):.2e} rad" if e else ""))
PY
)
error=$(grep -m1 '^error' "$tag-plant.log" | cut -c1-120 || true)
echo "$mode p=$p seed=$seed: plant exit $plant_rc, controller exit $controller_rc; $summary; $(tail -1 "$tag-relay.log")${error:+; plant: $error}"
