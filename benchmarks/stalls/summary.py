"""One line for one `exowalk run` of idle_runs.sh: exit code, trip, lateness (timing.json), the
late cycles' accounting (timing.json stalls) and the independent probes' lateness over the
same wall-clock window (probe.c records: deadline, wake, real, steal0, steal1, ...).
usage: summary.py NAME RUN_DIR EXIT_CODE [PROBE.bin:LABEL ...]"""
import json
import sys

import numpy as np

DT = np.dtype([(k, "<i8") for k in ("deadline", "wake", "real", "steal0", "steal1", "wrun", "wdelay", "odelay")])


def main(name, run, rc, probes):
    try:
        t = json.load(open(f"{run}/timing.json"))
    except (OSError, ValueError):
        print(f"{name:10s} exit {rc}  (no timing.json)")
        return
    lat, st = t["lateness_us"], t.get("stalls") or {}
    trip = t["trip"]["reason"] + (f" {t['trip']['joint']}" if t["trip"].get("joint") else "")
    worst = max(st.get("late", []), key=lambda x: x["lateness_us"], default=None)
    w = (f"worst: {worst['kind']} ran {worst['ran_us'] / 1e3:.1f} waited {worst['waited_us'] / 1e3:.1f} "
         f"asleep {worst['asleep_us'] / 1e3:.1f} ms steal {worst.get('steal_ms', float('nan')):.0f} ms") if worst else "worst: -"
    line = (f"{name:10s} exit {rc} trip {trip:14s} phase {t.get('final_phase', '?'):8s} cycles {t['cycles']:6d} "
            f"max {lat.get('max', float('nan')) / 1e3:7.2f} ms  p99 {lat.get('p99', float('nan')):7.1f} us  "
            f"p99.9 {lat.get('p999', float('nan')):8.1f} us  overruns {t['overruns']:4d}  "
            f">1ms {st.get('late_cycles', '?')} ({w})")
    try:
        import pandas as pd
        wall = pd.read_csv(f"{run}/log.csv", usecols=["wall_time"]).wall_time
        t0, t1 = int(wall.iloc[0] * 1e9), int(wall.iloc[-1] * 1e9)
    except Exception:
        t0 = t1 = None
    for spec in probes:
        path, label = spec.split(":")
        try:
            r = np.fromfile(path, dtype=DT)
        except OSError:
            continue
        if t0 is not None:
            r = r[(r["real"] >= t0) & (r["real"] <= t1)]
        if len(r):
            lp = (r["wake"] - r["deadline"]) / 1e6
            m = lp > 3
            h = np.histogram((r["wake"][m] % 100_000_000) / 1e6, bins=20, range=(0, 100))[0]
            grid = f", {100 * h.max() / m.sum():.0f}% of >3ms on one 5 ms bin of 100 ms" if m.sum() >= 5 else ""
            line += f"  | probe {label}: max {lp.max():.2f} ms, >5ms {(lp > 5).sum()}{grid}"
    fifo = t.get("realtime", {}).get("sched_fifo", "")
    if not fifo.startswith("priority"):
        line += f"  | NO FIFO: {fifo}"
    if st.get("steal_ms"):
        line += "  | steal " + " ".join(f"{k} {v:.0f}" for k, v in st["steal_ms"].items()) + " ms"
    print(line)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:])
