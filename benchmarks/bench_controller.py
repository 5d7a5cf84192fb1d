"""Controller step and simulation cost, as ratios to the Pinocchio calls they make.

Run: python benchmarks/bench_controller.py [--repeat N]

Each figure is the median of several timed loops. The ratios (controller step / its
Pinocchio calls; plant step / its ABA calls) are what to compare across machines: both
sides are measured in the same run, so a slow or busy machine scales them together.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin

import rasmc
from rasmc.controllers import NominalCoriolisBound, RobustAdaptiveSMC
from rasmc.paper import paper_controller, run_example
from rasmc.parameters import Partition, base_parameters
from rasmc.regressor import Regressor


def timeit(fn, n: int, repeat: int) -> float:
    """Median seconds per call of ``fn`` over ``repeat`` loops of ``n`` calls."""
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        samples.append((time.perf_counter() - t0) / n)
    return statistics.median(samples)


def ur5_controller():
    robot = rasmc.load_robot("ur5")
    base = base_parameters(Regressor(robot))
    values = base.values()
    partition = Partition(base, base.names)  # estimate every base parameter
    return robot, RobustAdaptiveSMC(
        partition,
        c=5.0,
        gamma=0.1,
        delta=1.0,
        theta_hat_E0=0.8 * values,
        phi=0.2,
        coriolis_bound=NominalCoriolisBound(robot, margin=0.5),
    )


def bench_step(name, robot, ctrl, repeat, n=2000):
    rng = np.random.default_rng(0)
    q = robot.random_configuration(rng)
    v = rng.standard_normal(robot.nv)
    z = np.zeros(robot.nv)
    model, data = robot.model, robot.model.createData()
    t = [0.0]

    def step():
        t[0] += 1e-3
        ctrl.compute_torque(t[0], q, v, z, z, z)

    def pinocchio_calls():
        pin.computeJointTorqueRegressor(model, data, q, v, v)
        if isinstance(ctrl.coriolis_bound, NominalCoriolisBound):
            pin.computeCoriolisMatrix(model, data, q, v)

    def aba():
        pin.aba(model, data, q, v, z)

    for _ in range(10):  # the first calls load (or compile) the compiled step
        step()
    t_step = timeit(step, n, repeat)
    t_pin = timeit(pinocchio_calls, n, repeat)
    t_aba = timeit(aba, n, repeat)
    print(
        f"{name:<10} controller step {t_step * 1e6:8.1f} us | its Pinocchio calls "
        f"{t_pin * 1e6:7.1f} us | ratio {t_step / t_pin:5.1f}x | aba {t_aba * 1e6:6.1f} us"
    )
    return t_step, t_pin, t_aba


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    print(f"pinocchio {pin.__version__}, numpy {np.__version__}")
    two_link = rasmc.load_robot("two_link")
    bench_step("two_link", two_link, paper_controller(1), args.repeat)
    ur5, ctrl = ur5_controller()
    _, _, t_aba = bench_step("ur5", ur5, ctrl, args.repeat)

    walls = []
    for _ in range(max(1, args.repeat // 2)):
        run = run_example(1, figures=False)
        walls.append(run.wall_time_s)
    wall = statistics.median(walls)
    two_aba = timeit(
        lambda: pin.aba(two_link.model, two_link.data, np.zeros(2), np.zeros(2), np.zeros(2)),
        2000,
        args.repeat,
    )
    # Example 1: 6000 control steps; ABA calls per plant step: 4 (RK4, ARS) or 2 (midpoint).
    info = run.result.scenario
    calls = 6000 * info["substeps"] * (2 if info["integrator"] == "rk2" else 4)
    print(
        f"Example 1 (6 s, 1 kHz control, {info['integrator']} x{info['substeps']}): wall "
        f"{wall:.2f} s = {wall / 6.0:.3f} s per simulated second; its {calls} ABA calls (at "
        f"least: steps across a sign change are halved) alone take {calls * two_aba:.2f} s "
        f"(ratio {wall / (calls * two_aba):.1f}x)"
    )


if __name__ == "__main__":
    main()
