"""Experiments built from the engines, between them and the CLI (DESIGN.md).

A study declares the walks it needs as data (:mod:`exowalk.studies.walks`: a configuration, a
controller, a seed, a duration and the outputs wanted), runs each distinct walk once on a
process pool, and writes its files from the results. A command of :mod:`exowalk.cli` parses
its arguments, calls one function of a study and prints; nothing a study needs lives in the
CLI.

- :mod:`~exowalk.studies.walks`: the walk as data, its key, the pool;
- :mod:`~exowalk.studies.checks`: arguments checked as the configuration checks them;
- :mod:`~exowalk.studies.simulation`: one walk and its files (``exowalk simulate``);
- :mod:`~exowalk.studies.comparison`: every controller on one plant and seed (``exowalk compare``, Fig. 16);
- :mod:`~exowalk.studies.ground_walk`: controllers on the ground, the ground's summary lines;
- :mod:`~exowalk.studies.model_study`: "ARC designed for this plant";
- :mod:`~exowalk.studies.tuning`: the model design's table (``exowalk tune``);
- :mod:`~exowalk.studies.floor`: the paper's experiment on the floor, judged against issue 17's
  targets (``exowalk floor``);
- :mod:`~exowalk.studies.reproduce`: the whole experiment into one report (``exowalk reproduce``);
- :mod:`~exowalk.studies.plan_files`, :mod:`~exowalk.studies.sweeps`,
  :mod:`~exowalk.studies.views`, :mod:`~exowalk.studies.model_files`,
  :mod:`~exowalk.studies.benchmarks`: what ``exowalk plan``, ``sweep`` / ``ground-sweep``,
  ``animate`` / ``view``, ``model export`` and ``bench`` run.

Importing this package loads nothing heavy: every module imports its engines inside its functions.
"""
