"""``exowalk reproduce``: the paper's experiment (Section IV) end to end, into one report.

Plans the gait (files and Figs. 5-6 at the top of ``--out``), runs every controller on the
same simulated plant, disturbances, seed and reference (``--out/compare/<controller>/``), and
writes ``report.html`` with the counterparts of Figs. 5-16 and the paper's claims beside this
run's numbers, all with the paper's gains (``control.arc.design = "paper"``); then
(``--model-study``, on by default) "ARC designed for this plant" (``--out/arc_model/``), the
paper's experiment on the floor (``--ground``, ``--out/floor/``) and (``--units-experiment``)
the same comparison with every controller's output read as a motor-side torque
(``--out/compare_motor_units/``). The parts and their walks are :mod:`exowalk.studies.reproduce`:
every walk runs once, on a process pool of the machine's cores. The console shows one progress
bar (what finished last, an ETA), then a short summary, the time of each part and the report's path.
"""

from __future__ import annotations

from typing import Annotated, Optional

import typer

from exowalk.cli.app import app
from exowalk.cli.common import ConfigOpt, DurationOpt, OutOpt, PlantOpt, SeedOpt, get_config, out_dir, with_plant


@app.command("reproduce")
def reproduce(
    out: OutOpt,
    duration: DurationOpt = None,
    seed: SeedOpt = None,
    units_experiment: Annotated[bool, typer.Option(
        "--units-experiment/--no-units-experiment",
        help="Also compare with the controllers' output read as motor-side torque.")] = True,
    ground: Annotated[bool, typer.Option(
        "--ground/--no-ground",
        help="Also the paper's experiment on the floor: the healthy wearer with pd, pd-matched and arc on "
        "--floor-seeds, the contact phase against the clock, a passive and a hemiparetic wearer "
        "(exowalk floor).")] = True,
    floor_seeds: Annotated[str, typer.Option("--floor-seeds", help="Seeds of the floor experiment (comma list).")]
    = "0,1,2",
    ground_sweep: Annotated[bool, typer.Option(
        "--ground-sweep/--no-ground-sweep",
        help="Also walk PD and the best ARC of the comparison on the ground with the passive wearer and the "
        "48-walk grid of what the walk takes (issue 9's \"Walking on the ground\"; exowalk ground-sweep).")]
    = False,
    model_study: Annotated[bool, typer.Option(
        "--model-study/--no-model-study",
        help="Also run \"ARC designed for this plant\": the model design against pd, pd-matched, pd-ff.")] = True,
    long_walk: Annotated[float, typer.Option("--long-walk", help="Seconds of the model design's long walk.")] = 300.0,
    seeds: Annotated[str, typer.Option("--seeds", help="Further seeds of D_d for the model design (comma list).")]
    = "1,2,3,4",
    speed_change: Annotated[bool, typer.Option(
        "--speed-change/--no-speed-change", help="Also walk the model design through a change of speed.")] = True,
    quick: Annotated[bool, typer.Option(
        "--quick", help="A smoke run of every part: --duration 9 --long-walk 12 --seeds 1 --no-speed-change "
        "--floor-seeds 0 (these five options are then ignored).")] = False,
    workers: Annotated[Optional[int], typer.Option(
        "--workers", help="Processes of the walk pool (default: the cores this process may use; 0: no pool).",
        show_default=False)] = None,
    plant: PlantOpt = None,
    config: ConfigOpt = None,
) -> None:
    """Plan, simulate PD and every ARC variant, compare, and write report.html."""
    from exowalk.studies import reproduce as rep

    cfg = with_plant(get_config(config), plant)
    opts = rep.options(cfg, duration, seed, long_walk=long_walk, seeds=seeds, floor_seeds=floor_seeds, quick=quick,
                       units_experiment=units_experiment, ground=ground, ground_sweep=ground_sweep,
                       model_study=model_study, speed_change=speed_change, workers=workers)
    folder = out_dir(out)
    try:
        with _bar() as progress:
            res = rep.reproduce(cfg, folder, opts, progress=progress)
    except KeyboardInterrupt:  # Ctrl-C: the pool is shut down; what the parts wrote stays
        typer.echo(f"interrupted: the files written so far are in {folder}; no report.html", err=True)
        raise typer.Exit(130) from None
    for line in res.lines:
        typer.echo(line)
    typer.echo(f"{res.walks} walks on {opts.workers if opts.workers is not None else rep.cores()} processes; "
               "time: " + "; ".join(_time(k, v) for k, v in res.times.items()))
    typer.echo(f"wrote {res.report}")


def _time(name: str, v) -> str:
    """``the floor 97 s of work, done at 88 s`` (its walks and figures in the workers, and when
    its last figure was in, from the start); the plan and the total in wall seconds."""
    if name in ("total", "plan"):
        return f"{name} {v if name == 'total' else v[0]:.0f} s"
    busy, at = v
    return f"{name} {busy:.0f} s of work" + (f", done at {at:.0f} s" if at is not None else "")


class _bar:
    """One rich progress bar on stderr for the whole run (what finished last, done/total, ETA);
    nothing where stderr is no terminal."""

    def __enter__(self):
        import sys

        self.progress = None
        if not sys.stderr.isatty():
            return lambda done, total, text: None
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        self.progress = Progress(TextColumn("reproduce"), BarColumn(), TextColumn("{task.percentage:>3.0f} %"),
                                 TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                                 TextColumn("{task.fields[what]}"), console=Console(stderr=True), transient=True)
        self.task = None
        return self.update

    def update(self, done: float, total: float, text: str) -> None:
        if self.task is None:
            if total <= 0:
                return
            self.progress.start()
            self.task = self.progress.add_task("reproduce", total=total, what="")
        if total > 0:
            self.progress.update(self.task, completed=done, total=total, what=text[:48])
        else:
            self.progress.update(self.task, what=text[:48])

    def __exit__(self, *exc) -> None:
        if self.progress is not None:
            self.progress.stop()
