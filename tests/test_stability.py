"""Tip-over stability measures (swmr.stability): hand cases, frame independence, the two paths."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import swmr
from swmr import WHEEL_NAMES
from swmr.dynamics import RobotDynamics
from swmr.equilibrium import static_equilibrium
from swmr.errors import ParameterError, StabilityUndefined
from swmr.frames import rotation_from_euler_xyz
from swmr.simulate import simulate
from swmr.stability import (
    EDGE_ORDER,
    edge_half_dimension,
    force_angle,
    force_angle_per_edge,
    moment_height,
    net_wrench_from_base,
    net_wrench_whole_system,
    stability_row,
    support_moment_margins,
    support_polygon,
)

from tests.helpers import at_rest_scenario
from tests.robots import prismatic_arm_params, three_arms_params

# Every quantity here is a closed formula of double-precision inputs (no integration, no
# iteration): measured disagreements are ~1e-15 of the scale; 1e-9 (the bound) leaves six
# orders of margin while a wrong sign, lever or frame is off by order 1.
RTOL = 1e-9


@pytest.fixture(scope="module")
def robot():
    return swmr.build_robot(swmr.PAPER)


@pytest.fixture(scope="module")
def rest(robot):
    """(q, contact points (4, 3) FR, FL, BR, BL) of the paper robot in static equilibrium on flat ground."""
    dyn = RobotDynamics(robot, at_rest_scenario())
    q, v = static_equilibrium(dyn)
    ev = dyn.evaluate(0.0, q, v)
    return q, np.column_stack([ev.wheel_centre[:, :2], ev.ground])


def _contacts(robot, q, ground=0.0):
    """Ground points straight below the wheel centres (as swmr.dynamics applies the tire forces)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    centres = np.array([data.oMf[robot.wheels[w].frame_id].translation for w in WHEEL_NAMES])
    return np.column_stack([centres[:, :2], np.full(4, ground)])


def _swung(robot, rest):
    """The rest pose with both arms turned and reaching out to the left: CM off-centre in x and y."""
    q = rest[0].copy()
    for name, q1 in (("armR", 1.2), ("armL", 1.9)):
        q[robot.arms[name].idx_q] = (q1, 0.5, -0.3)
    return q


def _hand_edges(contacts):
    """Per edge of the flat rectangle: (name, inward horizontal unit u, point on the edge), by hand."""
    fr, fl, br, bl = contacts
    return {
        "FR-FL": (np.array([-1.0, 0.0]), fr),  # front edge: inside is behind it
        "FL-BL": (np.array([0.0, -1.0]), fl),  # left edge: inside is to its right
        "BL-BR": (np.array([1.0, 0.0]), bl),
        "BR-FR": (np.array([0.0, 1.0]), br),
    }


def _hand_measures(robot, com, contacts, force):
    """Support moments [N m], normalised margins and force-angle measures of the four edges, from
    the CM, the contact points (flat ground, z = 0, a rectangle) and a net force with no moment."""
    weight = robot.total_mass * robot.params.gravity
    half_wb = 0.5 * (robot.params.wheel.position("FR")[0] - robot.params.wheel.position("BR")[0])
    half_tr = 0.5 * (robot.params.wheel.position("FL")[1] - robot.params.wheel.position("FR")[1])
    out = {}
    for name, (u, p) in _hand_edges(contacts).items():
        dist = float(u @ (com[:2] - p[:2]))  # horizontal distance of the CM inside the edge
        h = float(com[2] - p[2])  # CM height above the ground
        f_u, f_z = float(u @ force[:2]), float(force[2])  # in the plane across the edge
        M = -f_z * dist + f_u * h  # weight times its lever, plus the inward push times the height
        half = half_wb if name in ("FR-FL", "BL-BR") else half_tr
        theta = math.atan2(dist, h) + math.atan2(f_u, -f_z)  # CM->edge from down, plus f from down
        f_norm = math.hypot(f_u, f_z)
        d = abs(dist * f_z - h * f_u) / f_norm  # edge to the force's line through the CM
        out[name] = (M, M / (weight * half), theta * d * f_norm)
    return out


def _assert_matches_hand(robot, q, v, a, contacts, force):
    wrench = net_wrench_whole_system(robot, q, v, a)
    polygon = support_polygon(contacts, np.ones(4, bool))
    hand = _hand_measures(robot, wrench.com, contacts, force)
    margins = support_moment_margins(polygon, wrench, robot)
    fa = force_angle_per_edge(polygon, wrench)
    scale = wrench.weight * 4.0  # [N m]: the weight times the robot's size
    for edge, (M, m, beta) in hand.items():
        assert margins[edge][0] == pytest.approx(M, rel=RTOL, abs=RTOL * scale), edge
        assert margins[edge][1] == pytest.approx(m, rel=RTOL, abs=RTOL), edge
        assert fa[edge] == pytest.approx(beta, rel=RTOL, abs=RTOL * scale), edge
    worst = min(hand, key=lambda e: hand[e][2])
    assert force_angle(polygon, wrench) == (pytest.approx(hand[worst][2], rel=RTOL), worst)
    return wrench, polygon, hand


# --- the support polygon ---------------------------------------------------------------------------


def test_support_polygon_orders_wheels_counter_clockwise_and_names_edges(robot, rest):
    """Four wheels: the rows (given FR, FL, BR, BL) come back in EDGE_ORDER, turning
    counter-clockwise seen from above (positive shoelace area), with the four named edges."""
    contacts = rest[1]
    poly = support_polygon(contacts, np.ones(4, bool))
    assert poly.wheels == EDGE_ORDER == ("FR", "FL", "BL", "BR")
    assert poly.edges == ("FR-FL", "FL-BL", "BL-BR", "BR-FR")
    np.testing.assert_array_equal(poly.points, contacts[[0, 1, 3, 2]])
    x, y = poly.points[:, 0], poly.points[:, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0.0


@pytest.mark.parametrize(
    "lifted, edges",
    [
        ("FR", ("FL-BL", "BL-BR", "BR-FL")),
        ("FL", ("FR-BL", "BL-BR", "BR-FR")),
        ("BR", ("FR-FL", "FL-BL", "BL-FR")),
        ("BL", ("FR-FL", "FL-BR", "BR-FR")),
    ],
)
def test_support_polygon_with_three_wheels_is_the_triangle(rest, lifted, edges):
    """With one wheel off the ground the polygon is the triangle of the other three, still
    counter-clockwise, its edges named by their wheels (one of them the diagonal)."""
    in_contact = np.array([w != lifted for w in WHEEL_NAMES])
    poly = support_polygon(rest[1], in_contact)
    assert poly.edges == edges
    assert lifted not in poly.wheels and len(poly.points) == 3
    x, y = poly.points[:, 0], poly.points[:, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0.0


def test_support_polygon_refuses_bad_input(rest):
    """Wrong shapes and a non-finite contact point of a wheel in contact are refused by name."""
    with pytest.raises(ParameterError, match="contact_points"):
        support_polygon(rest[1][:3], np.ones(3, bool))
    with pytest.raises(ParameterError, match="in_contact"):
        support_polygon(rest[1], np.ones(3, bool))
    bad = rest[1].copy()
    bad[2, 2] = np.nan
    with pytest.raises(ParameterError, match=r"contact_points\[BR\]"):
        support_polygon(bad, np.ones(4, bool))
    assert support_polygon(bad, np.array([True, True, False, True])).edges == ("FR-FL", "FL-BL", "BL-FR")


def test_edge_half_dimension_is_half_track_or_wheelbase(robot):
    """Side edges: half the track (1.7 m); front and rear: half the wheelbase (2 m); a diagonal:
    half the rectangle's altitude over it, 3.4 * 4 / (2 * 5.25)."""
    assert edge_half_dimension(robot, "FL-BL") == pytest.approx(1.7, rel=1e-12)
    assert edge_half_dimension(robot, "BR-FR") == pytest.approx(1.7, rel=1e-12)
    assert edge_half_dimension(robot, "FR-FL") == pytest.approx(2.0, rel=1e-12)
    assert edge_half_dimension(robot, "BL-BR") == pytest.approx(2.0, rel=1e-12)
    assert edge_half_dimension(robot, "BL-FR") == pytest.approx(3.4 * 4.0 / (2 * math.hypot(3.4, 4.0)), rel=1e-12)
    with pytest.raises(ParameterError, match="edge"):
        edge_half_dimension(robot, "FR-XX")


# --- hand cases ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("pose", ["home", "swung"])
def test_at_rest_margins_and_force_angle_match_hand_calculation(robot, rest, pose):
    """At rest on flat ground (v = a = 0; the equilibrium's pose, and the same with both arms
    swung out to the left), each edge's support moment is the weight times the CM's horizontal
    distance inside it, the margin that over the half track or wheelbase, and the force-angle
    measure atan(dist / h) * dist * weight; MHS is the support moment over the inertia about the
    edge summed body by body (parallel axes)."""
    q = rest[0] if pose == "home" else _swung(robot, rest)
    contacts = rest[1] if pose == "home" else _contacts(robot, q)
    zero = np.zeros(robot.model.nv)
    weight_vec = robot.total_mass * np.array(robot.model.gravity.linear)
    wrench, polygon, hand = _assert_matches_hand(robot, q, zero, zero, contacts, weight_vec)
    if pose == "home":  # the paper robot's wheels are centred on its CM at home
        for edge, (_, m, _) in hand.items():
            assert m == pytest.approx(1.0, rel=1e-6), edge  # the equilibrium's sink moves the CM ~1e-7
    else:
        assert hand["FL-BL"][1] < 0.9  # the swing moves the CM to the left

    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    mhs = {}
    for edge, (u, p) in _hand_edges(contacts).items():
        axis = np.array([u[1], -u[0], 0.0])  # u turned clockwise: counter-clockwise along the polygon
        I_edge = 0.0
        for j in range(1, robot.model.njoints):
            Y, M = robot.model.inertias[j], data.oMi[j]
            r = M.act(np.array(Y.lever)) - p
            r_perp = r - (r @ axis) * axis
            I_edge += axis @ M.rotation @ Y.inertia @ M.rotation.T @ axis + Y.mass * r_perp @ r_perp
        mhs[edge] = hand[edge][0] / I_edge
    worst = min(mhs, key=mhs.get)
    assert moment_height(polygon, wrench, robot, q) == (pytest.approx(mhs[worst], rel=RTOL), worst)


@pytest.mark.parametrize("accel", [(3.0, 0.0), (0.0, -2.5), (-4.0, 6.0), (15.0, 0.0)])
def test_known_horizontal_acceleration_adds_dalembert_force(robot, rest, accel):
    """A rigid robot (every joint acceleration 0, no rotation, v = 0) accelerating horizontally
    at a: the net wrench is m (g - a) at the CM with no moment, and the margins and force-angle
    measures equal the hand values with d'Alembert's force -m a added. Forward acceleration
    unloads the front wheels, as it should: the margin of BL-BR, which they carry, drops; at
    15 m/s^2, more than g times the CM's distance over its height, it is negative, and so is the
    force-angle measure."""
    q = _swung(robot, rest)
    contacts = _contacts(robot, q)
    a_world = np.array([accel[0], accel[1], 0.0])
    a = np.zeros(robot.model.nv)
    a[:3] = pin.XYZQUATToSE3(q[:7]).rotation.T @ a_world  # base frame; v = 0: no cross term
    v = np.zeros(robot.model.nv)
    force = robot.total_mass * (np.array(robot.model.gravity.linear) - a_world)
    wrench, _, hand = _assert_matches_hand(robot, q, v, a, contacts, force)
    np.testing.assert_allclose(wrench.moment, 0.0, atol=RTOL * wrench.weight)
    still = _hand_measures(robot, wrench.com, contacts, robot.total_mass * np.array(robot.model.gravity.linear))
    if accel[0] > 0:
        assert hand["BL-BR"][0] < still["BL-BR"][0] and hand["FR-FL"][0] > still["FR-FL"][0]
    if accel[0] > 12.0:  # beyond the onset about the rear edge
        assert hand["BL-BR"][0] < 0.0 and hand["BL-BR"][2] < 0.0


# --- frame independence -------------------------------------------------------------------------------


def _rotated_state(q, R, t):
    """q with the base pose moved by the rigid motion x -> R x + t (v, a: base frame, unchanged)."""
    q2 = q.copy()
    M = pin.SE3(R, t) * pin.XYZQUATToSE3(q[:7])
    q2[:7] = pin.SE3ToXYZQUAT(M)
    return q2


def _all_measures(robot, q, v, a, contacts, path=net_wrench_whole_system):
    wrench = path(robot, q, v, a)
    poly = support_polygon(contacts, np.ones(4, bool))
    margins = support_moment_margins(poly, wrench, robot)
    return (
        {e: m for e, (m, _) in margins.items()},
        force_angle_per_edge(poly, wrench),
        moment_height(poly, wrench, robot, q),
    )


def _assert_same_measures(one, two):
    for a, b in zip(one[:2], two[:2]):
        assert a.keys() == b.keys()
        scale = max(abs(x) for x in a.values())
        for edge in a:
            assert b[edge] == pytest.approx(a[edge], rel=RTOL, abs=RTOL * scale), edge
    assert two[2][1] == one[2][1] and two[2][0] == pytest.approx(one[2][0], rel=RTOL)


def _moving_state(robot, rest):
    q = _swung(robot, rest)
    rng = np.random.default_rng(10)
    return q, 0.5 * rng.standard_normal(robot.model.nv), 2.0 * rng.standard_normal(robot.model.nv)


def test_rotating_robot_and_ground_about_world_z_changes_nothing(robot, rest):
    """The same moving state (arms swung, random v and a) turned by 0.7 rad about world z and
    shifted, with its contact points: every margin, force-angle and MHS value is unchanged."""
    q, v, a = _moving_state(robot, rest)
    contacts = _contacts(robot, q)
    R, t = pin.exp3(np.array([0.0, 0.0, 0.7])), np.array([3.0, -2.0, 0.0])
    q2 = _rotated_state(q, R, t)
    _assert_same_measures(_all_measures(robot, q, v, a, contacts), _all_measures(robot, q2, v, a, contacts @ R.T + t))


@pytest.mark.parametrize("path", [net_wrench_whole_system, net_wrench_from_base])
def test_rotating_robot_ground_and_gravity_about_any_axis_changes_nothing(robot, rest, path):
    """The measures are frame-free: the robot, its contact points and gravity turned together
    about an arbitrary axis (a tilted world) give the same values, by either path."""
    q, v, a = _moving_state(robot, rest)
    contacts = _contacts(robot, q)
    R, t = pin.exp3(np.array([0.4, -0.9, 0.3])), np.array([1.0, 2.0, -0.5])
    model = pin.Model(robot.model)
    model.gravity.linear = R @ robot.model.gravity.linear
    tilted = dataclasses.replace(robot, model=model)
    q2 = _rotated_state(q, R, t)
    one = _all_measures(robot, q, v, a, contacts, path)
    two = _all_measures(tilted, q2, v, a, contacts @ R.T + t, path)
    _assert_same_measures(one, two)


# --- path (a) against path (b) --------------------------------------------------------------------------


def _assert_paths_agree(robot, q, v, a, external_moment=(0.0, 0.0, 0.0)):
    wa = net_wrench_whole_system(robot, q, v, a, external_moment=external_moment)
    wb = net_wrench_from_base(robot, q, v, a, external_moment=external_moment)
    F = max(wa.weight, np.abs(wa.force).max())  # the force scale [N]
    N = max(np.abs(wa.moment).max(), 10.0 * F)  # [N m]: the force times the robot's size (~10 m)
    np.testing.assert_allclose(wb.force, wa.force, rtol=RTOL, atol=RTOL * F)
    np.testing.assert_allclose(wb.moment, wa.moment, rtol=RTOL, atol=RTOL * N)
    np.testing.assert_allclose(wb.com, wa.com, rtol=RTOL, atol=RTOL * 10.0)
    assert wb.weight == pytest.approx(wa.weight, rel=1e-12)
    return max(np.abs(wb.force - wa.force).max() / F, np.abs(wb.moment - wa.moment).max() / N)


unit = st.floats(-1.0, 1.0, allow_nan=False)


@st.composite
def states(draw, model):
    """Any base orientation and position, joints over a full turn (suspension over +-0.3 m),
    rates up to 3, accelerations up to 10 (SI), a heading moment up to 1e5 N m."""
    q = np.zeros(model.nq)
    q[:3] = draw(hnp.arrays(float, 3, elements=st.floats(-10.0, 10.0)))
    euler = draw(hnp.arrays(float, 3, elements=st.floats(-np.pi, np.pi)))
    q[3:7] = pin.Quaternion(rotation_from_euler_xyz(*euler)).coeffs()
    q[7:] = np.pi * draw(hnp.arrays(float, model.nq - 7, elements=unit))
    v = 3.0 * draw(hnp.arrays(float, model.nv, elements=unit))
    a = 10.0 * draw(hnp.arrays(float, model.nv, elements=unit))
    nn = 1e5 * draw(hnp.arrays(float, 3, elements=unit))
    return q, v, a, nn


@pytest.mark.slow
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_paths_agree_at_random_states(robot, data):
    """At 200 random states (any orientation, v, a, external moment) the whole-system wrench (a)
    and the base free body with the closed-form arm reactions (b) agree to 1e-9 relative."""
    q, v, a, nn = data.draw(states(robot.model))
    q[robot.suspension_idx_q] *= 0.3 / np.pi
    _assert_paths_agree(robot, q, v, a, nn)


@pytest.mark.parametrize("params", [prismatic_arm_params, three_arms_params], ids=["prismatic", "three_arms"])
def test_paths_agree_on_other_robots(params):
    """The same agreement on a robot with a prismatic joint in an arm, and on one with three arms
    of 1, 3 and 6 joints (one mounted tilted): path (b) is general, not the paper robot's."""
    other = swmr.build_robot(params())

    @settings(max_examples=40, deadline=None)
    @given(data=st.data())
    def check(data):
        q, v, a, nn = data.draw(states(other.model))
        q[other.suspension_idx_q] *= 0.3 / np.pi
        for arm, p in zip(other.arms.values(), other.params.arms):
            prismatic = np.array([t is swmr.JointType.PRISMATIC for t in p.joint_types])
            q[arm.idx_q] = np.where(prismatic, q[arm.idx_q] / np.pi, q[arm.idx_q])  # +-1 m
        _assert_paths_agree(other, q, v, a, nn)

    check()


@pytest.fixture(scope="module")
def paper_run():
    return simulate(swmr.Scenario.paper())  # 8 s, 801 samples, ~1.2 s


@pytest.mark.slow
def test_paths_agree_along_the_paper_manoeuvre(robot, paper_run):
    """Every sample of the paper manoeuvre (8 s: the arms' quintic swing, the waves), heading moment
    from drive_Nn: paths (a) and (b) agree to 1e-9 relative."""
    res = paper_run
    worst = 0.0
    for k in range(len(res.t)):
        nn = (0.0, 0.0, float(res.df["drive_Nn"].iloc[k]))
        worst = max(worst, _assert_paths_agree(robot, res.q[k], res.v[k], res.a[k], nn))
    assert len(res.t) > 800 and worst < RTOL


def test_stability_row_along_the_paper_manoeuvre(robot, paper_run):
    """On the paper manoeuvre all four wheels stay loaded and every measure stays positive;
    the row's margin is the smallest normalised support moment and names its edge."""
    res = paper_run
    dyn = RobotDynamics(robot, swmr.Scenario.paper())  # contact points and tire forces of each sample
    for k in range(0, len(res.t), 25):
        ev = dyn.evaluate(float(res.t[k]), res.q[k], res.v[k])
        contacts = np.column_stack([ev.wheel_centre[:, :2], ev.ground])
        row = stability_row(robot, res.q[k], res.v[k], res.a[k], contacts, ev.tire,
                            external_moment=(0.0, 0.0, ev.drive[2]))  # fmt: skip
        assert row["wheels_in_contact"] == 4
        assert row["stab_fa"] > 0 and row["stab_mhs"] > 0 and row["stab_margin"] > 0
        poly = support_polygon(contacts, ev.tire > 0)
        margins = support_moment_margins(poly, net_wrench_whole_system(robot, res.q[k], res.v[k], res.a[k],
                                                                       external_moment=(0, 0, ev.drive[2])), robot)
        assert row["stab_margin"] == min(m for _, m in margins.values())
        assert margins[row["stab_edge"]][1] == row["stab_margin"]


def test_support_moments_equal_the_moments_of_the_simulated_tire_forces(robot, paper_run):
    """Against the simulation's own ground forces: at every 5th sample of the paper manoeuvre, each
    edge's support moment from the net non-support wrench equals the moment about that edge of
    the forces the simulation applies at the contact points (tire forces, vertical, and the
    course keeper's FT and Ffric shared among the wheels in contact): the support balances the
    net wrench exactly, so an edge's margin is what the wheels off that edge carry."""
    res = paper_run
    dyn = RobotDynamics(robot, swmr.Scenario.paper())
    for k in range(0, len(res.t), 5):
        q, v = res.q[k], res.v[k]
        ev = dyn.evaluate(float(res.t[k]), q, v)
        contacts = np.column_stack([ev.wheel_centre[:, :2], ev.ground])
        ft, ffric, nn = ev.drive
        R = pin.XYZQUATToSE3(q[:7]).rotation
        yaw = math.atan2(-R[0, 1], R[0, 0])  # as swmr.dynamics takes it
        n_contact = int(np.sum(ev.tire > 0.0))
        hx = (ft * math.cos(yaw) - ffric * math.sin(yaw)) / n_contact
        hy = (ft * math.sin(yaw) + ffric * math.cos(yaw)) / n_contact
        forces = {w: np.array([hx, hy, ev.tire[i]]) for i, w in enumerate(WHEEL_NAMES)}
        points = dict(zip(WHEEL_NAMES, contacts))
        wrench = net_wrench_whole_system(robot, q, v, ev.a, external_moment=(0.0, 0.0, nn))
        margins = support_moment_margins(support_polygon(contacts, ev.tire > 0.0), wrench, robot)
        for edge, (M, _) in margins.items():
            first, second = edge.split("-")
            axis = (points[second] - points[first]) / np.linalg.norm(points[second] - points[first])
            by_tires = sum(axis @ np.cross(points[w] - points[first], forces[w]) for w in WHEEL_NAMES)
            assert M == pytest.approx(by_tires, rel=RTOL, abs=RTOL * wrench.weight * 4.0), (res.t[k], edge)


# --- undefined states --------------------------------------------------------------------------------


def test_measures_refuse_fewer_than_three_contacts(robot, rest):
    """Two wheels on the ground (tipping): every measure raises StabilityUndefined saying how
    many wheels touch and why; stability_row gives NaN, NaN, NaN and "" (and counts 2 wheels)."""
    q, contacts = rest
    zero = np.zeros(robot.model.nv)
    wrench = net_wrench_whole_system(robot, q, zero, zero)
    poly = support_polygon(contacts, np.array([False, True, False, True]))
    assert poly.edges == ()
    for measure in (
        lambda: force_angle(poly, wrench),
        lambda: moment_height(poly, wrench, robot, q),
        lambda: support_moment_margins(poly, wrench, robot),
    ):
        with pytest.raises(StabilityUndefined, match=r"only 2 wheels in contact \(FL, BL\).*tipping or airborne"):
            measure()
    row = stability_row(robot, q, zero, zero, contacts, np.array([0.0, 5e4, 0.0, 5e4]))
    assert row["wheels_in_contact"] == 2 and row["stab_edge"] == ""
    assert all(math.isnan(row[c]) for c in ("stab_fa", "stab_mhs", "stab_margin"))
    airborne = stability_row(robot, q, zero, zero, contacts, np.zeros(4))
    assert airborne["wheels_in_contact"] == 0 and math.isnan(airborne["stab_margin"])


def test_measures_refuse_zero_net_force(robot, rest):
    """Free fall (the whole robot accelerating at g, no rotation): the net force is zero and
    every measure raises StabilityUndefined naming it; stability_row gives NaN and ""."""
    q, contacts = rest
    v = np.zeros(robot.model.nv)
    a = np.zeros(robot.model.nv)
    a[:3] = pin.XYZQUATToSE3(q[:7]).rotation.T @ robot.model.gravity.linear
    wrench = net_wrench_whole_system(robot, q, v, a)
    assert np.abs(wrench.force).max() < 1e-9 * wrench.weight
    poly = support_polygon(contacts, np.ones(4, bool))
    for measure in (
        lambda: force_angle(poly, wrench),
        lambda: moment_height(poly, wrench, robot, q),
        lambda: support_moment_margins(poly, wrench, robot),
    ):
        with pytest.raises(StabilityUndefined, match="net non-support force is zero.*free fall"):
            measure()
    row = stability_row(robot, q, v, a, contacts, np.full(4, 1e4))
    assert row["wheels_in_contact"] == 4 and row["stab_edge"] == ""
    assert all(math.isnan(row[c]) for c in ("stab_fa", "stab_mhs", "stab_margin"))


def test_bad_state_is_refused_by_name(robot, rest):
    """A state of the wrong size, a non-finite tire force or external moment: ParameterError
    naming the field, never a number."""
    q, contacts = rest
    zero = np.zeros(robot.model.nv)
    with pytest.raises(ParameterError, match=r"^v = "):
        net_wrench_whole_system(robot, q, zero[:-1], zero)
    with pytest.raises(ParameterError, match="external_moment"):
        net_wrench_from_base(robot, q, zero, zero, external_moment=(0.0, np.nan, 0.0))
    with pytest.raises(ParameterError, match="tire_forces"):
        stability_row(robot, q, zero, zero, contacts, np.array([1.0, np.nan, 1.0, 1.0]))
