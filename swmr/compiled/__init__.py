"""The compiled hot path: the force laws, terrain, arm reference and hybrid solve in numba
kernels around Pinocchio's own RNEA and CRBA (which are called, never rewritten).

The pure-Python path (:mod:`swmr.dynamics`, :class:`swmr.simulate.Integrator`) stays the
readable reference; ``tests/test_compiled.py`` holds the two equal to 1e-12.
"""

from __future__ import annotations


def compiled_integrator(dyn, fallback):
    """A compiled integrator of ``dyn``, or ``fallback(dyn)`` told why not (see
    :func:`swmr.simulate.make_integrator`)."""
    integ = fallback(dyn)
    integ.engine = "python"
    integ.fallback_reason = "the compiled path is not built yet"
    integ.describe = lambda: {"engine": "python", "engine_note": integ.fallback_reason}
    return integ
