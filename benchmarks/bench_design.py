"""Cost of the gain design next to the run it is for (UR5).

Run: python benchmarks/bench_design.py [--repeat N]

Prints the median wall time of one :func:`rasmc.design.design` for the UR5 (4 s minimum-jerk
reference, 120 samples) and of one simulated second of the same closed loop (1 kHz, RK4 with
10 substeps), and their ratio. Both are measured in the same run, so the ratio is what to
compare across machines. The target is one design ≤ 0.2 s.
"""

from __future__ import annotations

import argparse

from _timing import median_time

import rasmc
from rasmc.controllers import RobustAdaptiveSMC
from rasmc.design import design
from rasmc.trajectories import MinimumJerk


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    robot = rasmc.load_robot("ur5")
    base = rasmc.base_parameters(rasmc.Regressor(robot))
    part = rasmc.Partition(base, estimated=base.names)
    q0 = robot.mid_range()
    ref = MinimumJerk([q0, q0 + 0.3, q0], times=[0.0, 1.5, 3.0])

    t_design = median_time(lambda: design(part, ref, duration=4.0), args.repeat)
    ctl = RobustAdaptiveSMC(part, reference=ref, duration=4.0)
    plant = rasmc.Plant(robot)
    t_sim = median_time(
        lambda: rasmc.simulate(ctl, plant, ref, duration=1.0), max(1, args.repeat // 2)
    )
    print(f"one UR5 design (120 samples):   {t_design * 1e3:8.1f} ms  (target <= 200 ms)")
    print(f"one simulated UR5 second:       {t_sim * 1e3:8.1f} ms")
    print(f"design / simulated second:      {t_design / t_sim:8.3f}")


if __name__ == "__main__":
    main()
