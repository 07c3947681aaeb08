"""Model B (the paper's analytical base model) on its own and against model A."""

from __future__ import annotations

import numpy as np
import pytest

from swmr import PAPER, WHEEL_NAMES
from swmr.analytical import AnalyticalModel, EquilibriumNotFound, simulate_analytical, small_angle_rotation, wrench_affine
from swmr.closed_form import ArmMotion, BaseMotion, arm_wrenches
from swmr.errors import SimulationDiverged, SwmrError
from swmr.frames import rotation_from_euler_xyz
from swmr.maneuver import Scenario
from swmr.simulate import simulate
from swmr.terrain import Flat
from swmr.verify.compare import compare_results, shortened_paper_scenario

MAIN = ["base_z", "base_roll", "base_pitch"] + [f"susp_force_{w}" for w in WHEEL_NAMES]


@pytest.fixture(scope="module")
def full_and_quarter():
    """A - B tables on the shortened paper manoeuvre at the paper's terrain and at 1/4 of it."""
    out = {}
    for scale in (1.0, 0.25):
        sc = shortened_paper_scenario(3.0, terrain_scale=scale)
        a, b = simulate(sc), simulate_analytical(sc)
        out[scale] = (a, b, compare_results({"A": a, "B": b}).set_index("channel"))
    return out


def test_small_angle_rotation_is_first_order_exact():
    """(21b) differs from Rx Ry Rz by O(angle^2): 4x smaller when roll and pitch halve."""
    errs = [
        np.abs(small_angle_rotation(a, -a, 0.7) - rotation_from_euler_xyz(a, -a, 0.7)).max()
        for a in (0.1, 0.05)
    ]
    assert errs[0] < 0.1**2 and 3.5 < errs[0] / errs[1] < 4.5


def test_wrench_is_affine_in_the_base_acceleration(rng):
    """W_1 = W0 + A nudot reproduces the closed form at a random base acceleration (the linear
    system B solves each step rests on this), at a rotated base and a moving arm."""
    model = AnalyticalModel(shortened_paper_scenario(1.0))
    g = np.array([0.0, 0.0, -PAPER.gravity])
    for _ in range(3):
        R = rotation_from_euler_xyz(*rng.normal(scale=0.3, size=3))
        nu, nudot = rng.normal(size=6), rng.normal(size=6)
        motion = ArmMotion(rng.normal(size=3), rng.normal(size=3), rng.normal(size=3))
        pos = rng.normal(size=3)
        W0, A_f, A_n = wrench_affine(model.geoms[0], BaseMotion(pos, R, nu, np.zeros(6)), motion, gravity=g)
        W = arm_wrenches(model.geoms[0], BaseMotion(pos, R, nu, nudot), motion, gravity=g)
        scale = np.abs(W.f[0]).max() + np.abs(W.n[0]).max()
        np.testing.assert_allclose(W0.f[0] + A_f @ nudot, W.f[0], atol=1e-10 * scale)
        np.testing.assert_allclose(W0.n[0] + A_n @ nudot, W.n[0], atol=1e-10 * scale)


def test_equilibrium_carries_the_weight_through_the_suspension():
    """At rest the tires carry 27,436 kg, each suspension its corner load (A's preload), and each
    wheel its suspension force plus its own weight: the wheel equation (28) needs F_susp (the
    printed paper's equation, without it, would leave every wheel accelerating at F_susp / m_t)."""
    model = AnalyticalModel(shortened_paper_scenario(1.0))
    y = model.equilibrium(0.0)
    dy, out = model.evaluate(0.0, y, outputs=True)
    np.testing.assert_allclose(out["tire"].sum(), 27_436 * PAPER.gravity, rtol=1e-9)
    np.testing.assert_allclose(out["susp"], model.preload, rtol=1e-9)
    np.testing.assert_allclose(out["tire"], out["susp"] + PAPER.wheel.mass * PAPER.gravity, rtol=1e-9)
    assert np.max(np.abs(dy[6:])) < 1e-8  # accelerations [m/s^2, rad/s^2]
    # the printed (28) would give m_t Zddot = F_tire - m_t g = F_susp: tens of g
    assert np.all(model.preload / PAPER.wheel.mass > 60 * PAPER.gravity)


@pytest.mark.slow
def test_b_has_every_contract_column(full_and_quarter):
    """B fills the data contract (base, wheels, arms, wrenches, course keeper)."""
    from swmr.result import CONTRACT_COLUMNS, STABILITY_COLUMNS

    _, b, _ = full_and_quarter[1.0]
    # every column but the tip-over ones (swmr.stability), which model B does not compute (yet)
    assert set(CONTRACT_COLUMNS) - set(STABILITY_COLUMNS) <= set(b.df.columns)
    assert np.all(np.isfinite(b.df.to_numpy()))


@pytest.mark.slow
def test_a_and_b_are_close_but_not_equal(full_and_quarter):
    """The paper's reduced model follows A to a few percent on the paper terrain.

    Measured nRMS(A - B), 3 s, arms lifting 0.5-2.5 s: base z 0.9%, roll 1.4%, pitch 0.3%,
    suspension forces 1.1-2.1%; wrench components up to ~10% where they hardly vary (f1_y, n1_x).
    The differences are B's simplifications (module docstring of swmr.analytical)."""
    _, _, t = full_and_quarter[1.0]
    nrms = t.loc[MAIN, "nrms_diff"]
    assert nrms.max() < 0.05, nrms.to_dict()
    assert nrms.min() > 1e-4  # a different model: if B equalled A to round-off, something is shared
    for arm in PAPER.arm_names:
        assert t.loc[[f"{arm}_f1_z", f"{arm}_n1_y", f"{arm}_tau2"], "nrms_diff"].max() < 0.1


@pytest.mark.slow
def test_a_b_differences_shrink_at_a_quarter_of_the_terrain(full_and_quarter):
    """Small-angle terms and the vertical-only wheels matter less on a gentler ground: at 1/4
    of the paper's terrain amplitude the normalized A - B differences of base z, roll, pitch and
    every suspension force are smaller (measured: by 1.7x to 3.9x), the absolute ones by > 3x."""
    full, quarter = full_and_quarter[1.0][2], full_and_quarter[0.25][2]
    ratio = full.loc[MAIN, "nrms_diff"] / quarter.loc[MAIN, "nrms_diff"]
    assert (ratio > 1.4).all(), ratio.to_dict()
    ratio_abs = full.loc[MAIN, "max_abs_diff"] / quarter.loc[MAIN, "max_abs_diff"]
    assert (ratio_abs > 3.0).all(), ratio_abs.to_dict()


class _HoleTerrain(Flat):
    """Flat ground whose height is NaN everywhere (a heightmap with holes, say)."""

    def height(self, x, y):
        return np.full(np.broadcast(np.asarray(x), np.asarray(y)).shape, np.nan)

    def height_and_slope(self, x, y):
        n = len(x)
        return np.full(n, np.nan), np.zeros(n), np.zeros(n)


@pytest.mark.slow
def test_unconverged_equilibrium_is_an_error():
    """B's equilibrium never returns a state whose accelerations exceed the tolerance: an
    unreachable tolerance, or a ground that gives NaN, raise with the residual in the message."""
    model = AnalyticalModel(shortened_paper_scenario(1.0))
    with pytest.raises(EquilibriumNotFound, match=r"did not converge in 30 Newton steps: residual [0-9.e-]+ ") as info:
        model.equilibrium(0.0, tol=0.0)
    assert isinstance(info.value, SwmrError) and isinstance(info.value, RuntimeError)
    assert 0.0 < info.value.residual < 1e-8  # converged to round-off, but not to tol = 0
    holed = AnalyticalModel(shortened_paper_scenario(1.0).replace(terrain=_HoleTerrain()))
    with pytest.raises(EquilibriumNotFound, match=r"gives non-finite accelerations: residual nan"):
        holed.equilibrium(0.0)


def test_divergence_raises_simulation_diverged_with_the_partial_result():
    """A 50 ms step is far beyond RK4's limit for the 35 Hz wheel mode: B blows up within a
    second, and says when, in which channel, with the last good state and the samples so far."""
    sc = Scenario.paper().replace(terrain=Flat(), duration=20.0, dt=0.05, output_dt=0.1)
    with pytest.raises(SimulationDiverged, match=r"the analytical model diverged at t = [0-9.]+ s: \w+ = ") as info:
        simulate_analytical(sc)
    err = info.value
    assert isinstance(err, SwmrError) and isinstance(err, RuntimeError)
    assert 0.0 < err.time < 20.0 and err.channel.startswith(("base_", "wheel_"))
    nq, nv = len(err.last_good_q), len(err.last_good_v)
    assert (nq, nv) == (17, 16) and np.all(np.isfinite(err.last_good_q)) and np.all(np.isfinite(err.last_good_v))
    partial = err.partial
    assert partial.info["status"] == "diverged" and len(partial) >= 1
    assert partial.t[-1] < err.time and partial.q.shape == (len(partial), nq)
    assert list(partial.df["t"]) == list(partial.t)
