"""The compiled hot path: the force laws, terrain, arm reference and hybrid solve in numba
kernels around Pinocchio's own RNEA and CRBA (which are called, never rewritten).

The pure-Python path (:mod:`swmr.dynamics`, :class:`swmr.simulate.Integrator`) stays the
readable reference; ``tests/test_compiled.py`` holds the two equal to 1e-12.
"""

from __future__ import annotations


def compiled_integrator(dyn, fallback):
    """The compiled integrator of ``dyn`` or, where the compiled path does not support the
    scenario, ``fallback(dyn)`` whose ``describe()`` says why (see
    :func:`swmr.simulate.make_integrator`)."""
    from swmr.compiled.integrator import CompiledIntegrator, unsupported

    reason = unsupported(dyn)
    if reason is None:
        return CompiledIntegrator(dyn)
    integ = fallback(dyn)
    integ.describe = lambda: {"engine": "python", "engine_note": reason}
    return integ
