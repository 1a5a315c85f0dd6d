"""rtwatch: every 100 ms, every SCHED_FIFO/RR task that is not a kernel thread (its CPU, priority,
cumulative run time from /proc/PID/task/TID/schedstat), the load average and each CPU's steal.
JSON lines on stdout. usage: rtwatch.py SECONDS [EXCLUDE_PID]"""
import json
import os
import sys
import time

secs = float(sys.argv[1]); excl = int(sys.argv[2]) if len(sys.argv) > 2 else -1
end = time.monotonic() + secs
me = os.getpid()
while time.monotonic() < end:
    t = time.time(); rt = []
    for p in os.listdir("/proc"):
        if not p.isdigit() or int(p) in (me,):
            continue
        try:
            for tid in os.listdir(f"/proc/{p}/task"):
                with open(f"/proc/{p}/task/{tid}/stat", "rb") as f:
                    s = f.read().decode()
                comm = s[s.index("(") + 1:s.rindex(")")]
                fl = s[s.rindex(")") + 2:].split()
                ppid, policy, prio, cpu = int(fl[1]), int(fl[38]), int(fl[37]), int(fl[36])
                if policy in (1, 2) and ppid != 2 and int(p) != 2:
                    with open(f"/proc/{p}/task/{tid}/schedstat") as f:
                        run = int(f.read().split()[0])
                    rt.append([int(p), int(tid), comm, prio, cpu, run])
        except (OSError, ValueError, IndexError):
            continue
    steal = []
    with open("/proc/stat") as f:
        for line in f:
            if line.startswith("cpu") and line[3].isdigit():
                steal.append(int(line.split()[8]) * 10)
    print(json.dumps({"t": t, "load": os.getloadavg()[0], "steal_ms": steal, "rt": rt}), flush=True)
    time.sleep(max(0.0, 0.1 - (time.time() - t)))
