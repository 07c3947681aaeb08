"""The kernels' first use in a process, paid once, before a run's clock starts, and reported."""

from __future__ import annotations

import time

import numpy as np

from swmr.errors import SwmrError

_warmed: set[str] = set()
"""The engines ("paper", "tire") whose kernels this process has compiled or loaded."""


def warm_up(kind: str, dyn, make) -> float:
    """Compile (or load from numba's cache) every kernel a run of ``kind`` calls, once per process,
    on a level copy of ``dyn``'s scenario (never on its own terrain, which may not hold the home
    configuration); returns the seconds it took, 0.0 if done already.

    The step and rates kernels through ``make(level_dyn)`` (an integrator of that kind), and those
    of a recorded sample: the plausibility monitor's scan and the stability row; for tire traction
    the driver's.
    """
    if kind in _warmed:
        return 0.0
    _warmed.add(kind)  # first: the integrator made below must not warm up again
    from swmr.checks import PlausibilityMonitor
    from swmr.dynamics import RobotDynamics
    from swmr.stability.measures import stability_values
    from swmr.terrain import Flat

    t0 = time.perf_counter()
    level = RobotDynamics(dyn.robot, dyn.scenario.replace(terrain=Flat()))
    integ = make(level)
    q, v = level.robot.home_configuration(), np.zeros(level.model.nv)
    q[2] += 0.5  # wheels clear of the ground: no contact search can fail
    z = np.zeros(8) if level.tire_traction else None
    try:
        if level.tire_traction:
            from swmr.compiled.tire_step import CompiledDriver

            driver = CompiledDriver.of(level.driver)
            inputs = level.driver_inputs(0.0, q, v)
            level.apply_command(driver.command(inputs), v)
            driver.path_errors(inputs.x, inputs.y, inputs.yaw)
        ev = integ.evaluate(0.0, q, v, z)
        a, dz = integ.rates(0.0, q, v, z)
        integ.step(0.0, q, v, 1e-3, a, z, dz) if z is not None else integ.step(0.0, q, v, 1e-3, a)
        contact = ev.tires.contact if ev.tires is not None else np.column_stack((ev.wheel_centre[:, :2], ev.ground))
        stability_values(level.robot, q, v, ev.a, contact, ev.tire, 0.0)
        PlausibilityMonitor(level).observe(0.0, q, v, ev)
    except (SwmrError, np.linalg.LinAlgError):  # only the compilation matters here; a run reports its own
        pass
    return time.perf_counter() - t0


def warm_all() -> None:
    """Compile (or load from numba's cache) the kernels of both tractions now, on the paper robot:
    for a process that forks workers (the sweep's fork server), so that each starts warm."""
    from swmr.compiled.integrator import CompiledIntegrator
    from swmr.compiled.tire_step import CompiledTireIntegrator
    from swmr.dynamics import RobotDynamics
    from swmr.maneuver import Scenario
    from swmr.model import build_robot
    from swmr.params import PAPER, with_value

    for kind, params, make in (("paper", PAPER, CompiledIntegrator),
                               ("tire", with_value(PAPER, "traction", "tire"), CompiledTireIntegrator)):
        scenario = Scenario.paper().replace(robot=params)
        warm_up(kind, RobotDynamics(build_robot(params), scenario), make)
