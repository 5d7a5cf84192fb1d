"""Cost of writing a run's figures: plots.save_run_figures next to the way it was done before.

Run: python benchmarks/bench_figures.py [--repeat N]

For two results (the xarm7 scenario of issue 12, 4.5 s, and the paper's Example 1, 6 s, both
at 1 kHz), prints the median wall time of writing ``figure.png`` and the five panel PNGs

- the old way (written here): :func:`rasmc.plots.plot_result` through pyplot, then each
  panel again as its own figure with ``tight_layout`` and ``loc="best"`` legends;
- :func:`rasmc.plots.save_run_figures`: one render, crops, fixed layout;

each measured warm (in this process, after one call of each) and cold (a fresh Python that
loads the saved result, imports what it needs and writes the files once: what ``rasmc run``
pays), and the ratio old / new. Both ways are measured in the same run, so the ratios are
what to compare across machines.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from _timing import median_time

XARM7 = {
    "name": "xarm7_bench",
    "robot": {"name": "xarm7"},
    "reference": {
        "kind": "minimum_jerk",
        "waypoints": [
            [0.0, -0.3, 0.0, 0.6, 0.0, 0.9, 0.0],
            [0.4, 0.0, 0.3, 0.9, 0.2, 1.1, 0.3],
            [0.0, -0.3, 0.0, 0.6, 0.0, 0.9, 0.0],
        ],
        "times": [0.0, 2.0, 4.0],
    },
    "controller": {"type": "rasmc", "theta_hat_E0": "nominal"},
    "partition": {"parameterization": "base", "estimated": "all"},
    "simulation": {"duration": 4.5, "q0": [0.0, -0.3, 0.0, 0.6, 0.0, 0.9, 0.0]},
}

OLD = """
def old_way(result, d, title):
    import matplotlib
    if "matplotlib.pyplot" not in sys.modules:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rasmc import plots
    plt.close(plots.plot_result(result, d / "figure.png", title=title))
    for panel in plots.PANELS:
        ax = plots.plot_panel(result, panel)
        ax.figure.tight_layout()
        ax.figure.savefig(d / f"{panel}.png", dpi=110)
        plt.close(ax.figure)


def new_way(result, d, title):
    from rasmc import plots
    plots.save_run_figures(result, d, title=title)
"""

COLD = """
import sys, time
from pathlib import Path
from rasmc.results import load_result
result = load_result(sys.argv[1])
{old}
fn = {{"old": old_way, "new": new_way}}[sys.argv[2]]
t0 = time.perf_counter()
fn(result, Path(sys.argv[3]), "bench")
print(time.perf_counter() - t0)
"""

namespace: dict = {"sys": sys}
exec(OLD, namespace)  # the same two functions here and in the cold runs
old_way, new_way = namespace["old_way"], namespace["new_way"]


def cold_time(saved: Path, way: str, out: Path, repeat: int) -> float:
    code = COLD.format(old=OLD)
    samples = []
    for _ in range(repeat):
        proc = subprocess.run(
            [sys.executable, "-c", code, str(saved), way, str(out)],
            capture_output=True,
            text=True,
            check=True,
        )
        samples.append(float(proc.stdout.split()[-1]))
    return statistics.median(samples)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    from rasmc.scenario import run_scenario

    results = {
        "xarm7 scenario, 4.5 s (7 joints, 63 estimates)": run_scenario(XARM7).result,
        "paper Example 1, 6 s (2 joints)": run_scenario("paper_example1").result,
    }
    print(f"{'result':56s} {'old [s]':>8s} {'new [s]':>8s} {'old/new':>8s}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for k, (label, result) in enumerate(results.items()):
            saved, out_old, out_new = tmp / f"r{k}", tmp / f"o{k}", tmp / f"n{k}"
            result.save(saved)
            out_old.mkdir()
            out_new.mkdir()
            old_way(result, out_old, "bench")  # warm both: fonts, caches
            new_way(result, out_new, "bench")
            warm_old = median_time(lambda r=result, d=out_old: old_way(r, d, "bench"), args.repeat)
            warm_new = median_time(lambda r=result, d=out_new: new_way(r, d, "bench"), args.repeat)
            cold_old = cold_time(saved, "old", out_old, args.repeat)
            cold_new = cold_time(saved, "new", out_new, args.repeat)
            for how, a, b in (("warm", warm_old, warm_new), ("cold", cold_old, cold_new)):
                print(f"{label + ', ' + how:56s} {a:8.3f} {b:8.3f} {a / b:8.2f}")


if __name__ == "__main__":
    main()
