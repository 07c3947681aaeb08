"""The fast stability row (one compiled kernel, Pinocchio ``Data`` kept per robot) against its
readable reference, :func:`swmr.stability.measures.stability_row_reference`: at random states of
the paper robot, of the test robots (prismatic, three arms), of URDF arms (UR5 and Panda) and of the
tire robot, along the paper manoeuvre and a tire run as recorded, and at the edge cases (a wheel in
the air, fewer than three in contact, free fall, coinciding contacts, the CM on an axis, NaN and
wrongly shaped input)."""

from __future__ import annotations

import dataclasses
import math
import threading

import numpy as np
import pinocchio as pin
import pytest

import swmr
from swmr import PAPER, WHEEL_NAMES, standard_maneuvers
from swmr.dynamics import RobotDynamics
from swmr.errors import ParameterError
from swmr.frames import rotation_from_euler_xyz
from swmr.params import is_prismatic
from swmr.simulate import simulate
from swmr.stability import measures
from swmr.stability.measures import (
    MEASURE_COLUMNS,
    _edges,
    _inertia_about_axes,
    edge_half_dimension,
    net_wrench_whole_system,
    stability_row,
    stability_row_reference,
    support_polygon,
)
from tests.robots import prismatic_arm_params, three_arms_params

# Both rows are closed formulas of the same double-precision inputs, spelled as the same scalar
# operations in the same order: they agree to the bit (the margin must: tests/test_stability.py
# compares the row's margin with support_moment_margins with ==). The bound asked here is 1e-12 of
# each quantity's scale (a few thousand roundings of the largest term), so that a reordering of
# the sums on another platform would still pass while a wrong term is off by order 1.
RTOL = 1e-12

def _ur5_panda_params():
    """The paper base carrying example-robot-data's UR5 and Panda (as tests/test_urdf_robot.py)."""
    from swmr.urdf_arm import ArmSpec
    from tests.robots import example_robot_data_urdf

    ur5 = ArmSpec.from_urdf(example_robot_data_urdf("ur_description/urdf/ur5_robot.urdf"), root="base_link",
                            tip="tool0", mount=(-1.5, -0.9, 0.5), name="ur5")  # fmt: skip
    panda = ArmSpec.from_urdf(example_robot_data_urdf("panda_description/urdf/panda.urdf"), root="panda_link0",
                              tip="panda_link8", mount=(-1.5, 0.9, 0.5), name="panda")  # fmt: skip
    return dataclasses.replace(PAPER, name="swmr_ur5_panda", arms=(ur5, panda))


ROBOT_PARAMS = {
    "paper": lambda: PAPER,
    "prismatic": prismatic_arm_params,
    "three_arms": three_arms_params,
    "ur5_panda": _ur5_panda_params,
    "tire": standard_maneuvers.tire_robot,
}


@pytest.fixture(scope="module", params=list(ROBOT_PARAMS))
def any_robot(request):
    return swmr.build_robot(ROBOT_PARAMS[request.param]())


@pytest.fixture(scope="module")
def paper_robot_here():
    return swmr.build_robot(PAPER)


def _random_sample(robot, rng, *, lifted=0):
    """A random state and support: any base orientation, joints over a full turn (suspension
    +-0.3 m, prismatic joints +-1 m), rates up to 3 and accelerations up to 10 (SI), a heading
    moment up to 1e5 N m; contact points within 0.5 m (0.3 m in z) of a 4 m x 2 m rectangle round
    the base, tire forces up to 5e4 N, ``lifted`` wheels at zero (their contact point sometimes NaN:
    a wheel in the air has none)."""
    model = robot.model
    q = pin.neutral(model)
    q[:3] = rng.uniform(-10.0, 10.0, 3)
    q[3:7] = pin.Quaternion(rotation_from_euler_xyz(*rng.uniform(-np.pi, np.pi, 3))).coeffs()
    joints = np.arange(7, model.nq)
    q[joints] = np.pi * rng.uniform(-1.0, 1.0, len(joints))
    q[robot.suspension_idx_q] *= 0.3 / np.pi
    for arm in robot.params.arms:
        idx = np.asarray(robot.arms[arm.name].idx_q)
        prismatic = np.array([is_prismatic(t) for t in arm.joint_types])
        q[idx[prismatic]] /= np.pi
    v = 3.0 * rng.uniform(-1.0, 1.0, model.nv)
    a = 10.0 * rng.uniform(-1.0, 1.0, model.nv)
    nn = 1e5 * rng.uniform(-1.0, 1.0, 3)
    corners = np.array([[2.0, -1.0, 0.0], [2.0, 1.0, 0.0], [-2.0, -1.0, 0.0], [-2.0, 1.0, 0.0]])  # FR FL BR BL
    points = q[:3] + corners + rng.uniform(-1.0, 1.0, (4, 3)) * (0.5, 0.5, 0.3)
    tire = rng.uniform(0.0, 5e4, 4)
    off = rng.choice(4, size=lifted, replace=False)
    tire[off] = 0.0
    if lifted and rng.random() < 0.5:
        points[off[0]] = np.nan
    return q, v, a, points, tire, nn


def _scales(robot, q, v, a, points, tire, nn):
    """Per measure column, the scale of its value [its unit]: with ``S = |f| L + |n|`` (the net
    wrench's force times the largest CM-to-contact distance, plus its moment: a bound on any edge's
    support moment [N m]), pi S for the force angle, S / (smallest principal inertia about the CM)
    for the moment-height measure, S / (weight * smallest half dimension) for the margin."""
    w = net_wrench_whole_system(robot, q, v, a, external_moment=nn)
    loaded = tire > 0.0
    lever = max(float(np.linalg.norm(p - w.com)) for p in points[loaded])
    S = float(np.linalg.norm(w.force)) * lever + float(np.linalg.norm(w.moment))
    data = robot.model.createData()
    pin.ccrba(robot.model, data, q, v)
    smallest_inertia = float(np.linalg.eigvalsh(data.Ig.inertia)[0])
    half = min(edge_half_dimension(robot, f"{x}-{y}") for x in WHEEL_NAMES for y in WHEEL_NAMES if x != y)
    return {"stab_fa": math.pi * S, "stab_mhs": S / smallest_inertia, "stab_margin": S / (w.weight * half)}


def _assert_rows_equal(robot, fast, ref, scales=None):
    """The two rows agree: the same count and edge, each measure to RTOL of its scale (NaN where
    the other is NaN)."""
    assert fast["wheels_in_contact"] == ref["wheels_in_contact"]
    assert fast["stab_edge"] == ref["stab_edge"]
    for c in MEASURE_COLUMNS:
        if math.isnan(ref[c]):
            assert math.isnan(fast[c]), c
        else:
            assert abs(fast[c] - ref[c]) <= RTOL * scales[c], (c, fast[c], ref[c])
    return max((abs(fast[c] - ref[c]) / scales[c] for c in MEASURE_COLUMNS if not math.isnan(ref[c])), default=0.0)


def _kernel_only(robot, q, v, a, points, tire, nn):
    """The fast row, failing if it handed the sample to the reference (which it does for input it
    does not take as it stands): so that a comparison never compares the reference with itself."""

    def refused(*args, **kwargs):
        raise AssertionError("the fast row handed this sample to the reference")

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(measures, "stability_row_reference", refused)
        return stability_row(robot, q, v, a, points, tire, external_moment=nn)


def _compare(robot, q, v, a, points, tire, nn):
    fast = _kernel_only(robot, q, v, a, points, tire, nn)
    ref = stability_row_reference(robot, q, v, a, points, tire, external_moment=nn)
    scales = _scales(robot, q, v, a, points, tire, nn) if not math.isnan(ref["stab_margin"]) else None
    return _assert_rows_equal(robot, fast, ref, scales), fast


@pytest.mark.parametrize("lifted", [0, 1, 2, 4])
def test_fast_row_equals_the_reference_at_random_states(any_robot, lifted):
    """40 random states per robot (paper, prismatic arm, three arms, UR5 + Panda from their URDF
    files, the tire robot with steer and spin joints) with 0, 1, 2 or 4 wheels in the air: the same
    count and edge, each measure within 1e-12 of its scale (measured: 0, the same bits); with one
    wheel up the triangle's measures, with two or four the NaN row."""
    rng = np.random.default_rng(13 + lifted)
    worst = 0.0
    for _ in range(40):
        sample = _random_sample(any_robot, rng, lifted=lifted)
        err, fast = _compare(any_robot, *sample)
        worst = max(worst, err)
        assert fast["wheels_in_contact"] == 4 - lifted
        assert math.isnan(fast["stab_margin"]) == (lifted >= 2)
    assert worst <= RTOL


def _paper_samples(robot, res, dyn, every=1):
    for k in range(0, len(res.t), every):
        ev = dyn.evaluate(float(res.t[k]), res.q[k], res.v[k])
        contact = np.column_stack((ev.wheel_centre[:, :2], ev.ground))
        yield k, contact, ev


@pytest.mark.slow
def test_recorded_columns_along_the_paper_manoeuvre_equal_the_reference(paper_robot_here):
    """Every recorded sample of the paper manoeuvre (801, as simulate's recorder makes them: the
    ground points below the wheel centres, the heading moment Nn): the table's stab_ columns equal
    the reference row's to the bit, and its edges are the reference's."""
    robot = paper_robot_here
    sc = swmr.Scenario.paper()
    res = simulate(sc, robot=robot)
    dyn = RobotDynamics(robot, sc)
    edges = []
    for k, contact, ev in _paper_samples(robot, res, dyn):
        ref = stability_row_reference(robot, res.q[k], res.v[k], res.a[k], contact, ev.tire,
                                      external_moment=(0.0, 0.0, float(ev.drive[2])))  # fmt: skip
        for c in MEASURE_COLUMNS:
            assert res.df[c].iloc[k] == ref[c], (k, c)
        edges.append(ref["stab_edge"])
    assert len(edges) == 801 and res.df["stab_edge"].tolist() == edges


def test_recorded_columns_of_a_tire_run_equal_the_reference():
    """0.3 s of the fishhook with tire traction (the real contact points of the tire model):
    the recorded stab_ columns equal the reference row of the recorded state, contact points and
    normal forces at every sample."""
    sc = standard_maneuvers.fishhook(duration=0.3)
    res = simulate(sc)
    robot = swmr.build_robot(sc.robot)
    df = res.df
    for k in range(len(res.t)):
        contact = np.array([[df[f"contact_{x}_{w}"].iloc[k] for x in "xyz"] for w in WHEEL_NAMES])
        tire = np.array([df[f"tire_force_{w}"].iloc[k] for w in WHEEL_NAMES])
        ref = stability_row_reference(robot, res.q[k], res.v[k], res.a[k], contact, tire,
                                      external_moment=(0.0, 0.0, float(df["drive_Nn"].iloc[k])))  # fmt: skip
        assert df["wheels_in_contact"].iloc[k] == ref["wheels_in_contact"] == 4
        assert df["stab_edge"].iloc[k] == ref["stab_edge"]
        for c in MEASURE_COLUMNS:
            assert df[c].iloc[k] == ref[c], (k, c)


# --- the edge cases -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def rest_sample(paper_robot_here):
    """The paper robot at rest on its equilibrium (state, contact points, tire forces)."""
    from swmr.equilibrium import static_equilibrium
    from tests.helpers import at_rest_scenario

    dyn = RobotDynamics(paper_robot_here, at_rest_scenario())
    q, v = static_equilibrium(dyn)
    ev = dyn.evaluate(0.0, q, v)
    return q, v, ev.a, np.column_stack([ev.wheel_centre[:, :2], ev.ground]), ev.tire


def test_wheel_in_the_air_gives_the_triangle_of_the_other_three(paper_robot_here, rest_sample):
    """At rest, each wheel lifted in turn (tire force 0, its contact point NaN: no contact): the
    fast row's measures are the reference's, on the triangle of the other three wheels (its edge
    one of the triangle's), and a diagonal edge's half dimension is the rectangle's half altitude."""
    robot = paper_robot_here
    q, v, a, contact, tire = rest_sample
    for i, w in enumerate(WHEEL_NAMES):
        lifted, points = tire.copy(), contact.copy()
        lifted[i], points[i] = 0.0, np.nan
        err, fast = _compare(robot, q, v, a, points, lifted, (0.0, 0.0, 0.0))
        assert err <= RTOL and fast["wheels_in_contact"] == 3 and w not in fast["stab_edge"].split("-")
        poly = support_polygon(points, lifted > 0.0)
        assert fast["stab_edge"] in poly.edges


def test_fewer_than_three_wheels_free_fall_and_degenerate_polygons_give_the_nan_row(paper_robot_here, rest_sample):
    """The NaN row (NaN, NaN, NaN, "") with the right count where the reference gives it: two, one
    or no wheels in contact; free fall (the whole robot accelerating at g); two contact points at
    the same place (a zero-length edge); the CM on a tip-over axis."""
    robot = paper_robot_here
    q, v, a, contact, tire = rest_sample
    nan_cases = [(v, a, contact, tire * np.array(m, float)) for m in ([1, 1, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0])]
    falling = np.zeros(robot.model.nv)
    falling[:3] = pin.XYZQUATToSE3(q[:7]).rotation.T @ robot.model.gravity.linear
    nan_cases.append((np.zeros(robot.model.nv), falling, contact, tire))
    same = contact.copy()
    same[1] = same[0]  # FL at FR: the edge FR-FL has zero length
    nan_cases.append((v, a, same, tire))
    com = net_wrench_whole_system(robot, q, v, a).com
    on_axis = contact.copy()
    on_axis[0], on_axis[1] = com + (0.0, -1.0, 0.0), com + (0.0, 1.0, 0.0)  # edge FR-FL through the CM
    nan_cases.append((v, a, on_axis, tire))
    for vv, aa, points, forces in nan_cases:
        fast = _kernel_only(robot, q, vv, aa, points, forces, (0.0, 0.0, 0.0))
        ref = stability_row_reference(robot, q, vv, aa, points, forces)
        assert fast["stab_edge"] == ref["stab_edge"] and fast["wheels_in_contact"] == ref["wheels_in_contact"]
        assert all(math.isnan(fast[c]) and math.isnan(ref[c]) for c in MEASURE_COLUMNS)
        assert fast["stab_edge"] == "" and fast["wheels_in_contact"] == int(np.sum(forces > 0.0))


def _error(call):
    with pytest.raises(ParameterError) as info:
        call()
    return str(info.value)


@pytest.mark.parametrize(
    "what",
    ["q_nan", "v_inf", "a_nan", "q_short", "tire_nan", "tire_short", "contact_nan", "contact_shape",
     "moment_nan", "moment_short"],
)  # fmt: skip
def test_bad_input_raises_the_references_error(paper_robot_here, rest_sample, what):
    """A NaN or infinite state, tire force, contact point of a loaded wheel or external moment, or
    a wrong shape: the fast row raises the reference's ParameterError, the same message (the fast
    path hands such input to the reference). The recorder itself never passes a NaN state (it
    writes the NaN row for a diverging run's last sample)."""
    robot = paper_robot_here
    q, v, a, contact, tire = (np.array(x, dtype=float) for x in rest_sample)
    nn = np.zeros(3)
    if what == "q_nan":
        q[8] = np.nan
    elif what == "v_inf":
        v[2] = np.inf
    elif what == "a_nan":
        a[-1] = np.nan
    elif what == "q_short":
        q = q[:-1]
    elif what == "tire_nan":
        tire[2] = np.nan
    elif what == "tire_short":
        tire = tire[:3]
    elif what == "contact_nan":
        contact[3, 2] = np.nan
    elif what == "contact_shape":
        contact = contact[:, :2]
    elif what == "moment_nan":
        nn[1] = np.nan
    else:
        nn = nn[:2]
    args = (robot, q, v, a, contact, tire)
    fast = _error(lambda: stability_row(*args, external_moment=nn))
    assert fast == _error(lambda: stability_row_reference(*args, external_moment=nn))


def test_rows_from_threads_equal_the_rows_in_one_thread(paper_robot_here):
    """The fast row keeps its Pinocchio Data per robot and per thread: rows computed in two threads
    at once equal the same rows computed one by one."""
    robot = paper_robot_here
    rng = np.random.default_rng(5)
    samples = [_random_sample(robot, rng) for _ in range(60)]

    def rows():
        return [stability_row(robot, q, v, a, p, t, external_moment=nn) for q, v, a, p, t, nn in samples]

    alone = rows()
    out = [None, None]
    threads = [threading.Thread(target=lambda i=i: out.__setitem__(i, rows())) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert out[0] == alone and out[1] == alone


def test_reference_inertia_about_the_edges_is_the_parallel_axis_theorem(paper_robot_here, rest_sample):
    """The reference's inertia about an edge, written as scalar sums (:func:`_quad3`): equal to
    a^T I_c a + m |r|^2 computed with numpy's matrix products, to 1e-12 relative."""
    robot = paper_robot_here
    q, _, _, contact, tire = rest_sample
    edges = _edges(support_polygon(contact, tire > 0.0))
    got = _inertia_about_axes(robot, q, edges)
    data = robot.model.createData()
    pin.ccrba(robot.model, data, q, np.zeros(robot.model.nv))
    I_c, m, c = np.array(data.Ig.inertia), float(data.Ig.mass), np.array(data.com[0])
    for name, p, axis in edges:
        r = (np.eye(3) - np.outer(axis, axis)) @ (c - p)
        assert got[name] == pytest.approx(axis @ I_c @ axis + m * r @ r, rel=1e-12)


# --- the plausibility monitor's compiled scan -------------------------------------------------------


class _UserFlat(swmr.terrain.Flat):
    """A terrain of the user's (a subclass: it does not pack for the compiled queries)."""


def _monitor_cases():
    """(name, robot params, terrain): the paper terrain, a small heightmap (the base can stand off
    it), a terrain that does not pack, and URDF arms with velocity and effort limits."""
    from swmr.terrain import Heightmap

    x, y = np.linspace(-3.0, 3.0, 7), np.linspace(-2.0, 2.0, 5)
    bumpy = Heightmap(x, y, 0.05 * np.random.default_rng(0).normal(size=(7, 5)))
    return [
        ("paper", PAPER, swmr.Scenario.paper().terrain),
        ("heightmap", PAPER, bumpy),
        ("user_terrain", PAPER, _UserFlat(0.0)),
        ("ur5_panda", _ur5_panda_params(), swmr.terrain.Flat(0.0)),
    ]


def _monitor_samples(dyn, rng, n=80):
    """``n`` samples ``(t, q, v, ev)`` round the robot at rest: the first half ordinary, in the second
    half some past a check
    (base below the ground, a joint past its limit or its rates, travel past the stroke, a wheel
    in the air, the base off a heightmap, overturned) and some with a NaN (state, torque, ground)."""
    from swmr.equilibrium import static_equilibrium

    q0, v0 = static_equilibrium(dyn)
    ev0 = dyn.evaluate(0.0, q0, v0)
    limits = np.array([lim for arm in dyn.params.arms for lim in arm.position_limits]).reshape(-1, 2)
    middle = np.clip(q0[dyn.iq_arm], limits[:, 0] + 0.2, limits[:, 1] - 0.2)  # the Panda's home is outside
    out = []
    for k in range(n):
        q, v = q0.copy(), rng.choice([0.03, 0.3]) * rng.normal(size=len(v0))  # rates or torques the worst
        q[:2] += rng.normal(scale=0.5, size=2)
        q[2] += rng.normal(scale=0.05)
        q[dyn.iq_s] += rng.normal(scale=0.2, size=4)
        q[dyn.iq_arm] = middle + rng.normal(scale=0.05, size=len(dyn.iq_arm))
        tau = np.asarray(ev0.tau_arm) * rng.uniform(0.2, 2.4)  # the UR5 shoulder up to 0.95 of its effort limit
        centre, ground, tire = ev0.wheel_centre.copy(), np.asarray(ev0.ground, float).copy(), ev0.tire.copy()
        ground += rng.normal(scale=0.01, size=4)
        kind = rng.integers(0, 12) if k >= n // 2 else rng.choice([10, 11])  # the first half ordinary
        if kind == 10:  # ties: the first of equal travels and clearances is named
            q[dyn.iq_s] = q[dyn.iq_s[0]]
            centre[:, 2] = ground + 0.4
        if kind == 0:
            q[2] = -1.0  # base CM below the ground
        elif kind == 1:
            q[dyn.iq_arm[0]] = 20.0  # past any revolute limit
        elif kind == 2:
            v[dyn.iv_arm] *= 50.0  # rates past a URDF velocity limit
        elif kind == 3:
            q[dyn.iq_s[1]] = 0.7  # past the stroke
        elif kind == 4:
            tire[rng.integers(0, 4)] = 0.0  # a wheel in the air
        elif kind == 5:
            q[:2] = (40.0, 0.0)  # off the heightmap (the wheels' ground as it was)
        elif kind == 6:
            q[3:7] = (1.0, 0.0, 0.0, 0.0)  # upside down
        elif kind == 7:
            q[rng.integers(0, len(q))] = np.nan
        elif kind == 8:
            tau[0] = np.nan
        elif kind == 9:
            ground[2] = np.nan
        out.append((0.01 * k, q, v, dataclasses.replace(ev0, tau_arm=tau, wheel_centre=centre, ground=ground, tire=tire)))
    return out


@pytest.mark.parametrize("case", range(4), ids=[c[0] for c in _monitor_cases()])
def test_compiled_monitor_gives_the_checks_results(case):
    """80 samples in a row (ordinary ones and ones past every check, NaN ones), on the paper terrain,
    a heightmap the base can stand off, a terrain that does not pack, and URDF arms with velocity and
    effort limits: the monitor with the compiled scan returns the same error at the same sample and
    holds the same summary (every value, time and detail) after every sample as the one that runs
    every check in Python; more than 40 samples went through the compiled scan, some not."""
    from swmr.checks import PlausibilityMonitor
    from tests.helpers import at_rest_scenario

    name, params, terrain = _monitor_cases()[case]
    robot = swmr.build_robot(params)
    dyn = RobotDynamics(robot, at_rest_scenario(params, terrain=terrain))
    fast, ref = PlausibilityMonitor(dyn), PlausibilityMonitor(dyn, compiled=False)
    assert fast._scan is not None and ref._scan is None
    assert (fast._terrain_args is None) == (name == "user_terrain")
    kernel, passed = fast._scan, []

    def counted(*args):
        out = kernel(*args)
        passed.append(out[0])
        return out

    fast._scan = counted
    for t, q, v, ev in _monitor_samples(dyn, np.random.default_rng(case)):
        e_fast, e_ref = fast.observe(t, q, v, ev), ref.observe(t, q, v, ev)
        assert _error_fields(e_fast) == _error_fields(e_ref), t
        assert repr(fast.entries()) == repr(ref.entries()), t  # repr: NaN values compare as text
    assert sum(passed) > 40 and not all(passed), sum(passed)  # both paths taken


def _error_fields(err):
    if err is None:
        return None
    return str(err), err.check, err.time, repr(err.value)


# --- the recorder's block -----------------------------------------------------------------------------


def _recorder_block(robot, q, v, a, contact, tire, nn):
    """The stability block as swmr.simulate's recorder makes it from the reference row: NaN
    measures and code 0 for a state that is not finite, else the row with its edge encoded."""
    from swmr.result_writer import encode_text

    if not all(np.isfinite(x).all() for x in (q, v, a, tire)):
        return np.array([math.nan, math.nan, math.nan, 0.0, float(np.sum(tire > 0.0))])
    row = stability_row_reference(robot, q, v, a, contact, tire, external_moment=(0.0, 0.0, nn))
    code = encode_text("stab_edge", [row["stab_edge"]])[0]
    return np.array([row["stab_fa"], row["stab_mhs"], row["stab_margin"], code, row["wheels_in_contact"]])


def test_edge_values_are_the_result_files_codes():
    """stability_values codes the edge as the result files do (their table of stab_edge values)."""
    from swmr.result_writer import TEXT_COLUMNS

    assert measures.EDGE_VALUES == TEXT_COLUMNS["stab_edge"]


@pytest.mark.parametrize("lifted", [0, 1, 2])
def test_stability_values_equal_the_recorders_block(any_robot, lifted):
    """stability_values (for the recorder: an array, the edge as its code) equals the block the
    recorder makes from the reference row, to the bit (NaN where NaN), at 30 random states per
    robot and wheels lifted, and at NaN states (q, a or a tire force NaN: NaN measures, the count of
    the finite loaded wheels)."""
    from swmr.stability.measures import stability_values

    rng = np.random.default_rng(7 + lifted)
    for k in range(30):
        q, v, a, points, tire, nn = _random_sample(any_robot, rng, lifted=lifted)
        if k % 10 == 9:
            q = q.copy()
            q[rng.integers(0, len(q))] = np.nan
        elif k % 10 == 8:
            a = a.copy()
            a[0] = np.inf
        elif k % 10 == 7:
            tire = tire.copy()
            tire[3] = np.nan
        got = stability_values(any_robot, q, v, a, points, tire, nn[2])
        want = _recorder_block(any_robot, q, v, a, points, tire, nn[2])
        np.testing.assert_array_equal(got, want)  # NaN equal to NaN
