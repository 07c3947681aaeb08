"""The compiled hot path: the force laws, terrain, arm reference, tire and driver laws and the
hybrid solve in numba kernels around Pinocchio's own RNEA and CRBA (called, never rewritten).

- :mod:`swmr.compiled.integrator` (kernels in :mod:`swmr.compiled.paper`): the paper's traction;
- :mod:`swmr.compiled.tire_step` (kernels in :mod:`swmr.compiled.tire`): tire traction, with
  :class:`swmr.compiled.tire_step.CompiledDriver`;
- :mod:`swmr.compiled.terrain`, :mod:`swmr.compiled.reference`: the terrain queries and the
  manoeuvre's references both use; :mod:`swmr.compiled.wrench`: the closed-form wrench
  (:class:`swmr.closed_form.WrenchEvaluator`).

The pure-Python path (:mod:`swmr.dynamics`, :class:`swmr.simulate.Integrator`) stays the
readable reference; ``tests/test_compiled.py`` and ``tests/test_compiled_tire.py`` hold the two
equal to rounding. The kernels are compiled on first use and cached by numba in ``__pycache__``.
"""

from __future__ import annotations


def compiled_integrator(dyn, fallback):
    """The compiled integrator of ``dyn`` or, where the compiled path does not support the
    scenario, ``fallback(dyn)`` whose ``describe()`` says why (see
    :func:`swmr.simulate.make_integrator`)."""
    if dyn.tire_traction:
        from swmr.compiled.tire_step import CompiledDriver, CompiledTireIntegrator, unsupported

        reason = unsupported(dyn)
        if reason is None:
            if _driver_compiles(dyn.driver):  # the same laws on kernels, its state carried over
                dyn.driver = CompiledDriver.of(dyn.driver)
            return CompiledTireIntegrator(dyn)
    else:
        from swmr.compiled.integrator import CompiledIntegrator, unsupported

        reason = unsupported(dyn)
        if reason is None:
            return CompiledIntegrator(dyn)
    integ = fallback(dyn)
    integ.describe = lambda: {"engine": "python", "engine_note": reason}
    return integ


def _driver_compiles(driver) -> bool:
    """Whether :class:`swmr.compiled.tire_step.CompiledDriver` reproduces ``driver``: the exact
    built-in classes only (it reads their arrays; a subclass's own ``__call__`` or ``project``
    would be lost), else the driver stays Python (it runs once per step, outside the step)."""
    from swmr.driver import Driver, ReferencePath, SteeringProgram
    from swmr.maneuver import SpeedProfile

    program = driver.params.steering_program
    return (type(driver) is Driver and type(driver.speed) is SpeedProfile
            and type(driver.path) is ReferencePath and (program is None or type(program) is SteeringProgram))
