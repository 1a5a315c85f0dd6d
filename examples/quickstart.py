"""exowalk quickstart: plan the paper's gait, track it on the simulated exoskeleton, report, plot.

    python examples/quickstart.py [--controller arc] [--duration 20] [--seed 0] [--out out/quickstart]

Gives the same numbers as ``exowalk simulate --controller arc --duration 20 --seed 0``.
"""

import argparse
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import exowalk

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--controller", default="arc", choices=exowalk.controller_names())
ap.add_argument("--duration", type=float, default=20.0, help="seconds to simulate")
ap.add_argument("--seed", type=int, default=0, help="seed of the non-periodic disturbance D_d")
ap.add_argument("--config", default=None, help="TOML file overriding the paper's parameters")
ap.add_argument("--out", type=Path, default=Path("out/quickstart"))
args = ap.parse_args()

# 1. plan: DCM walking (Section II, eqs. 1-13) -> six periodic joint trajectories
cfg = exowalk.load_config(args.config)
plan = exowalk.plan_gait(cfg)
print(f"gait period {plan.period:.2f} s, repeated from {plan.periodic_start:.2f} s")

# 2. simulate: the controller at 1 kHz on the MuJoCo exoskeleton + wearer (eq. 14)
ctrl = exowalk.make_controller(args.controller, cfg, plan.trajectory)
log = exowalk.simulate(cfg, ctrl, plan.trajectory, duration=args.duration, seed=args.seed)

# 3. metrics: MAE and RMSE per joint in degrees (Section IV-B, Fig. 16); write the files
metrics = exowalk.log_metrics(log)  # the log holds data; analysis computes its metrics
for joint, m in metrics["joints"].items():
    print(f"{joint}: MAE {m['mae_deg']:.3f} deg  RMSE {m['rmse_deg']:.3f} deg")
exowalk.write_log(log, args.out)  # log.csv + metrics.json, as `exowalk simulate` writes them

# 4. plot: desired and measured left-leg angles, and the tracking error of every joint
fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
for j in ("lhp", "lkp"):
    i = exowalk.JOINTS.index(j)
    ax1.plot(log.t, np.rad2deg(log.qd[:, i]), "--", label=f"{j} desired")
    ax1.plot(log.t, np.rad2deg(log.q[:, i]), label=f"{j} measured")
ax2.plot(log.t, np.rad2deg(log.q - log.qd), lw=0.8, label=list(exowalk.JOINTS))
ax1.set_ylabel("angle [deg]")
ax2.set_ylabel("error [deg]")
ax2.set_xlabel("t [s]")
ax1.legend(ncol=2, fontsize=8)
ax2.legend(ncol=6, fontsize=7)
fig.savefig(args.out / "quickstart.png", dpi=100)
print(f"wrote {args.out / 'log.csv'}, {args.out / 'metrics.json'}, {args.out / 'quickstart.png'}")
