"""Correlate exowalk's late cycles with the independent probes (issue 10).

usage: correlate.py RUN_DIR [PROBE_A.bin (watching the loop)] [PROBE_B.bin ...] [--min-ms 2]
Prints, for each cycle of log.csv later than --min-ms: its lateness, the loop thread's run time
and run delay (from probe A's /proc/PID/schedstat samples) over the stall, the steal time of
each CPU over the stall (+ 30 ms after: steal is booked at the next tick), and each probe's own
largest lateness in the same window; then a summary line.
"""
import json
import sys
import numpy as np
import pandas as pd

DT = np.dtype([(k, "<i8") for k in ("deadline", "wake", "real", "steal0", "steal1", "wrun", "wdelay", "odelay")])


def load(p):
    r = np.fromfile(p, dtype=DT)
    return r


def main(argv):
    min_ms = 2.0
    if "--min-ms" in argv:
        i = argv.index("--min-ms"); min_ms = float(argv[i + 1]); del argv[i:i + 2]
    rtf = pid = None
    if "--rt" in argv:
        i = argv.index("--rt"); rtf = [json.loads(x) for x in open(argv[i + 1]) if x.strip()]; del argv[i:i + 2]
    if "--pid" in argv:
        i = argv.index("--pid"); pid = int(argv[i + 1]); del argv[i:i + 2]
    run, probes = argv[0], [load(p) for p in argv[1:]]
    rt_t = np.array([x["t"] for x in rtf]) if rtf else None
    log = pd.read_csv(f"{run}/log.csv", usecols=["cycle", "wall_time", "lateness_us", "compute_us"])
    late = log[log.lateness_us > 1e3 * min_ms]
    A = probes[0] if probes else None
    rows = []
    for _, c in late.iterrows():
        t1 = int(c.wall_time * 1e9); t0 = t1 - int(c.lateness_us * 1e3)
        row = {"cycle": int(c.cycle), "lat_ms": c.lateness_us / 1e3}
        for j, P in enumerate(probes):
            w = (P["real"] >= t0) & (P["real"] <= t1 + 2_000_000)
            lat = (P["wake"] - P["deadline"])[w]
            row[f"p{j}_max_ms"] = lat.max() / 1e6 if lat.size else float("nan")
            row[f"p{j}_n"] = int(w.sum())
        if A is not None:
            i0 = np.searchsorted(A["real"], t0) - 1; i1 = np.searchsorted(A["real"], t1)
            i2 = np.searchsorted(A["real"], t1 + 30_000_000)
            if 0 <= i0 and i1 < len(A) and i2 < len(A):
                row["loop_run_ms"] = (A["wrun"][i1] - A["wrun"][i0]) / 1e6
                row["loop_delay_ms"] = (A["wdelay"][i1] - A["wdelay"][i0]) / 1e6
                row["steal0_ms"] = (A["steal0"][i2] - A["steal0"][i0]) / 1e6
                row["steal1_ms"] = (A["steal1"][i2] - A["steal1"][i0]) / 1e6
                row["probe_span_ms"] = (A["real"][i1] - A["real"][i0]) / 1e6
        if rtf:  # other real-time tasks that ran in the samples around the stall (not the loop's process)
            j1 = int(np.searchsorted(rt_t, t1 / 1e9)); j0 = max(0, int(np.searchsorted(rt_t, t0 / 1e9)) - 1)
            if j1 < len(rtf):
                before = {(x[1]): x for x in rtf[j0]["rt"]}
                comp = []
                for x in rtf[j1]["rt"]:
                    if x[0] == pid or x[2] == "probe":
                        continue
                    b = before.get(x[1])
                    ran = (x[5] - b[5]) / 1e6 if b else float("nan")
                    if ran != 0:
                        comp.append(f"{x[2]}:{x[0]}/fifo{x[3]}/cpu{x[4]}/{ran:.0f}ms")
                row["rt_others"] = " ".join(comp) or "-"
                row["load"] = rtf[j1]["load"]
        rows.append(row)
    df = pd.DataFrame(rows)
    pd.set_option("display.width", 200)
    print(df.to_string(index=False, float_format=lambda x: f"{x:.2f}"))
    for j, P in enumerate(probes):
        lat = (P["wake"] - P["deadline"]) / 1e6
        s0 = (P["steal0"][-1] - P["steal0"][0]) / 1e6; s1 = (P["steal1"][-1] - P["steal1"][0]) / 1e6
        print(f"probe {j}: {len(P)} wakes, max lateness {lat.max():.2f} ms, >2 ms: {(lat > 2).sum()}, "
              f">5 ms: {(lat > 5).sum()}, >20 ms: {(lat > 20).sum()}; steal over its run cpu0 {s0:.0f} ms cpu1 {s1:.0f} ms")
    print(f"exowalk: {len(log)} cycles, max lateness {log.lateness_us.max() / 1e3:.2f} ms, > {min_ms} ms: {len(late)}")
    if len(df) and "loop_run_ms" in df and len(probes) > 1:
        for lo in (5.0, 20.0):
            big = df[df.lat_ms >= lo].dropna(subset=["loop_run_ms"])
            both = big[big.p0_max_ms >= 0.5 * big.lat_ms]
            one = big[(big.p0_max_ms < 0.5 * big.lat_ms) & (big.p1_max_ms >= 0.5 * big.lat_ms)]
            waited = big[big.loop_delay_ms >= 0.5 * big.lat_ms]
            asleep = big[(big.loop_delay_ms < 0.5 * big.lat_ms) & (big.loop_run_ms < 0.5 * big.lat_ms)]
            print(f"stalls >= {lo:.0f} ms: {len(big)}; the other CPU's probe as late too (whole VM): {len(both)}; "
                  f"only the loop's CPU (its probe as late): {len(one)}; loop asleep through it: {len(asleep)}, "
                  f"runnable-waiting: {len(waited)}; steal booked on the loop CPU: {(big.steal1_ms > 0).sum()}, "
                  f"on the other: {(big.steal0_ms > 0).sum()}")


if __name__ == "__main__":
    main(sys.argv[1:])
