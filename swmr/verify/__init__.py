"""Checks of swmr's models against each other: :mod:`swmr.verify.wrench` (closed form vs RNEA)
and :mod:`swmr.verify.compare` (whole simulations: Pinocchio, the analytical model, MuJoCo; import it
explicitly, it brings matplotlib), with its per-channel table in :mod:`swmr.verify.channel_table`
and the near-zero flags in :mod:`swmr.verify.near_zero`."""

from swmr.verify.wrench import (
    TOLERANCE,
    check_random_states,
    check_trajectory,
    checked_trajectory,
    compare_state,
    locate_arms,
    non_finite_rows,
    summarize,
    verdict,
    worst_case,
)

__all__ = [
    "TOLERANCE",
    "check_random_states",
    "check_trajectory",
    "checked_trajectory",
    "compare_state",
    "locate_arms",
    "non_finite_rows",
    "summarize",
    "verdict",
    "worst_case",
]
