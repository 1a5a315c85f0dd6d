#!/bin/bash
# idle_runs.sh: issue 10's idle measurements (run with the machine idle; ~24 min at the default
# DURATION=300 CAN_DURATION=120). Each run goes into /tmp/idle/<name>; two independent probes
# (probe.c: CLOCK_MONOTONIC, clock_nanosleep every 1 ms, FIFO below the loop) run alongside,
# one on the loop's CPU (1) and one on the other (0). One summary line per run, also in
# /tmp/idle/summary.txt.  Quick try:  DURATION=30 CAN_DURATION=20 bash benchmarks/stalls/idle_runs.sh
set -u
DURATION=${DURATION:-300}; CAN_DURATION=${CAN_DURATION:-120}
REPO=${REPO:-$(cd "$(dirname "$0")/../.." && pwd)}; OUT=${OUT:-/tmp/idle}; HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT"; : > "$OUT/summary.txt"
PROBE="$OUT/probe"
gcc -O2 -o "$PROBE" "$HERE/probe.c" 2>"$OUT/probe_build.txt" || PROBE=""
printf '[control]\nrate_hz = 250\n\n[hardware]\nperiod = 0.004\n' > "$OUT/can4.toml"
cd "$REPO"
echo "start $(date -u +%H:%M:%S) load $(cut -d' ' -f1-3 /proc/loadavg); $(.venv/bin/python -c 'from exowalk.hardware.realtime import os_report as r; d=r(); print(d["preempt"].split(":")[0] + "; rt " + d["rt_throttling"].split(":")[0])')" | tee -a "$OUT/summary.txt"

one() {  # one NAME SECONDS ARGS...
  local name=$1 secs=$2; shift 2
  local d="$OUT/$name"; rm -rf "$d"; mkdir -p "$d"
  local pa="" pb=""
  if [ -n "$PROBE" ]; then
    "$PROBE" 0 60 $((secs + 40)) "$d/probe_cpu0.bin" & pa=$!
    "$PROBE" 1 70 $((secs + 40)) "$d/probe_cpu1.bin" & pb=$!
  fi
  .venv/bin/exowalk run --duration "$secs" --out "$d" --no-estop-key "$@" > "$d/stdout" 2> "$d/stderr"
  local rc=$?
  [ -n "$pa" ] && kill "$pa" "$pb" 2>/dev/null; wait 2>/dev/null  # SIGTERM: the probes write their records and end
  .venv/bin/python "$HERE/summary.py" "$name" "$d" "$rc" "$d/probe_cpu0.bin:cpu0" "$d/probe_cpu1.bin:cpu1" \
    | tee -a "$OUT/summary.txt"
}

one pd_1  "$DURATION" --backend sim --controller pd
one pd_2  "$DURATION" --backend sim --controller pd
one pd_3  "$DURATION" --backend sim --controller pd
one arc   "$DURATION" --backend sim --controller arc
one can   "$CAN_DURATION" --backend canopen --controller pd --config "$OUT/can4.toml"
echo "end $(date -u +%H:%M:%S) load $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$OUT/summary.txt"
