"""Choice lists shared by the simulator and the scenario checker (imports nothing heavy)."""

#: Plant integrators of :func:`rasmc.simulation.simulate`.
INTEGRATORS = ("auto", "rk4", "rk2", "imex", "euler", "semi_implicit_euler")
#: Plant engines: Pinocchio's ABA integrated by rasmc, or MuJoCo stepping the same robot.
ENGINES = ("pinocchio", "mujoco")
