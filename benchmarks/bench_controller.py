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
    """The controller step next to the Pinocchio calls it makes, timed in alternation.

    "step" is the step as ``simulate`` calls it (the compiled law where it applies);
    "compute_torque" the public method, which also converts its inputs and copies ``τ``.
    Each repeat times the three one after the other, and the ratios are medians over the
    repeats, so a load that comes and goes affects both sides of a ratio alike.
    """
    rng = np.random.default_rng(0)
    q = robot.random_configuration(rng)
    v = rng.standard_normal(robot.nv)
    z = np.zeros(robot.nv)
    model, data = robot.model, robot.model.createData()
    t = [0.0]
    ctrl.reset()
    fast = ctrl._fast_step() if hasattr(ctrl, "_fast_step") else None
    inner = fast[0] if fast is not None else ctrl.compute_torque

    def step():
        t[0] += 1e-3
        inner(t[0], q, v, z, z, z)

    def public():
        t[0] += 1e-3
        ctrl.compute_torque(t[0], q, v, z, z, z)

    def pinocchio_calls():
        pin.computeJointTorqueRegressor(model, data, q, v, v)
        if isinstance(ctrl.coriolis_bound, NominalCoriolisBound):
            pin.computeCoriolisMatrix(model, data, q, v)

    for _ in range(10):  # the first calls load (or compile) the compiled step
        step()
        public()
    rows = []
    for _ in range(max(3, repeat)):
        rows.append([timeit(f, n, 1) for f in (step, public, pinocchio_calls)])
    rows = np.array(rows)
    t_step, t_public, t_pin = np.median(rows, axis=0)
    r_step = float(np.median(rows[:, 0] / rows[:, 2]))
    r_public = float(np.median(rows[:, 1] / rows[:, 2]))
    t_aba = timeit(lambda: pin.aba(model, data, q, v, z), n, repeat)
    print(
        f"{name:<10} step {t_step * 1e6:6.1f} us, compute_torque {t_public * 1e6:6.1f} us | its "
        f"Pinocchio calls {t_pin * 1e6:5.1f} us | ratio {r_step:4.1f}x (compute_torque "
        f"{r_public:4.1f}x) | aba {t_aba * 1e6:5.1f} us"
    )
    return r_step, r_public, t_aba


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
