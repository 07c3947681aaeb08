"""Importing this module compiles (or loads from numba's cache) every simulation kernel
(:func:`swmr.compiled.warm.warm_all`): a fork server lists it in its preload, so that the worker
processes it forks start with the kernels ready instead of loading them each."""

from swmr.compiled.warm import warm_all

warm_all()
