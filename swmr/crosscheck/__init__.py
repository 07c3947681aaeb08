"""Cross-checks of the whole simulation in a second engine.

- :mod:`swmr.crosscheck.mujoco`: the same robot in MuJoCo (model C), MJCF generated
  from the same :class:`~swmr.params.RobotParams`, the same force laws, stepped by
  MuJoCo's own RK4: an independent integrator and multibody code, not independent
  physics. Needs the ``[mujoco]`` extra; importing this package does not import MuJoCo.

The paper's own analytical model (model B) is :mod:`swmr.analytical`.
"""

from __future__ import annotations

__all__ = ["simulate_mujoco", "mjcf_string"]


def __getattr__(name: str):
    # lazy: ``from swmr.crosscheck import simulate_mujoco`` imports MuJoCo only when called
    if name in __all__:
        from swmr.crosscheck import mujoco as _mj

        return getattr(_mj, name)
    raise AttributeError(f"module 'swmr.crosscheck' has no attribute {name!r}")
