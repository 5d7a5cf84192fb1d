"""Scaling of a study on local processes: 8 runs on 2 workers against 1, in one run.

Run: python benchmarks/bench_study.py [--workers 2] [--runs 8] [--duration 2.0]

The study is the paper's Example 1 with the true Coulomb friction on a grid, each run
``--duration`` simulated seconds. Both timings are taken in the same run, one after the
other (1 worker first, then N), each on a fresh output folder, so the ratio is what to
compare across machines. On a machine that others load at the same time, the ratio drops:
the load averages printed beside the timings say how busy the machine was.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

from rasmc.study import run_study
from rasmc.study.schema import study_from_dict


def study(runs: int, duration: float):
    return study_from_dict(
        {
            "study": {
                "name": "bench",
                "scenario": "paper_example1",
                "set": {
                    "simulation.duration": duration,
                    "outputs.figures": False,
                    "plant.coulomb": [1.2, 0.8],
                },
            },
            "axis": [{"key": "plant.coulomb[0]", "values": np.linspace(0.5, 1.5, runs).tolist()}],
        }
    )


def timed(spec, workers: int) -> tuple[float, float, float]:
    """Wall time [s], the load average before it, and the runs' summed wall time [s]."""
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        outcome = run_study(spec, os.path.join(tmp, "out"), workers=workers)
        elapsed = time.perf_counter() - t0
    assert (outcome.table["status"] == "ok").all()
    return elapsed, load, float(outcome.table["wall_time_s"].sum())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--duration", type=float, default=2.0)
    args = parser.parse_args()
    spec = study(args.runs, args.duration)
    one, load1, _ = timed(spec, 1)
    many, load2, busy = timed(spec, args.workers)
    print(f"{args.runs} runs of {args.duration:g} s (Example 1), {os.cpu_count()} cores")
    print(f"  1 worker : {one:7.2f} s   (load average before: {load1:.1f})")
    print(f"  {args.workers} workers: {many:7.2f} s   (load average before: {load2:.1f})")
    print(f"  speed-up : {one / many:7.2f}x  (ideal {args.workers}x)")
    # Runs in flight at once (sum of the runs' wall times over the study's): ~N when the N
    # workers overlap, whatever CPU share the machine gives them.
    print(f"  overlap  : {busy / many:7.2f} runs in flight on average")
    if hasattr(os, "sched_getaffinity") and os.path.exists(
        "/proc/sys/kernel/sched_autogroup_enabled"
    ):
        with open("/proc/sys/kernel/sched_autogroup_enabled") as f:
            if f.read().strip() == "1" and max(load1, load2) > os.cpu_count():
                print(
                    "  note: autogroup scheduling is on and the machine is loaded: this "
                    "session's processes share one CPU share, so the speed-up is capped"
                )


if __name__ == "__main__":
    main()
