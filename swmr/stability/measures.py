"""Tip-over stability measures: the support polygon, the net non-support wrench, three measures.

The **support polygon** is made of the ground contact points of the wheels in contact (the points
where swmr applies the tire and drive forces: the ground point straight below each wheel centre,
see :mod:`swmr.dynamics`), ordered counter-clockwise seen from above (:data:`EDGE_ORDER`); its
edges are the tip-over axes, named by their wheels (``"FR-FL"`` ...).

The **net non-support wrench** (:class:`NetWrench`) is everything that acts on the robot except
the ground support, at the system CM: gravity, the external forces other than the support (the
course keeper's heading moment Nn), and minus the rate of change of the system's linear momentum
and of its angular momentum about the CM (d'Alembert). The support must balance it exactly, so
the robot stays on its polygon as long as that wrench turns it onto the polygon about every edge.
Two independent paths compute it and must agree (Newton's third law):

- (a) :func:`net_wrench_whole_system`: Pinocchio's centre of mass and centroidal momentum time
  variation of the whole robot;
- (b) :func:`net_wrench_from_base`: the sprung base as a free body, the arms entering only through
  their interaction wrenches of :mod:`swmr.closed_form` (the paper's eqs 18-19, reaction on the
  base ``-W_1``), plus the base's and the wheels' own gravity and inertia.

Notation (world frame throughout): ``p_c`` the system CM, ``p_i`` the contact points in polygon
order, edge i from ``p_i`` to ``p_{i+1}`` with unit axis ``a_i``; as the polygon turns
counter-clockwise about the ground normal, its inside lies to the left of ``a_i``. ``f``, ``n``
the net non-support force and moment about ``p_c``.

Signs: every measure is positive when stable, 0 at the onset of tip-over about its critical edge,
negative beyond. Every measure raises :class:`~swmr.errors.StabilityUndefined` with fewer than
three wheels in contact (tipping or airborne: there is no polygon) or a zero net force (free fall:
nothing presses the robot on the ground); :func:`stability_row` gives NaN (and ``""`` for the
edge) there instead, so that a time series can hold every sample.
"""

from __future__ import annotations

import math
import threading
import weakref
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pinocchio as pin

from swmr.closed_form import (
    arm_motion_from_pinocchio,
    base_motion_from_pinocchio,
    interaction_wrenches,
    robot_arm_geometries,
)
from swmr.errors import ParameterError, StabilityUndefined
from swmr.params import WHEEL_NAMES

EDGE_ORDER: tuple[str, ...] = ("FR", "FL", "BL", "BR")  # counter-clockwise seen from above (x forward, y left)

# A net force below this fraction of the weight counts as zero (free fall): the measures, all
# proportional to it, would be rounding noise of the momentum rate that cancels gravity.
ZERO_FORCE_FRACTION = 1e-9


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` of two 3-vectors (np.cross costs ten times more on one pair)."""
    return np.array((a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]))


# The per-edge geometry below spells every dot product, norm and projection out as scalar
# operations in a fixed order (``a0 b0 + a1 b1 + a2 b2``; ``x - a (a . x)`` for the projection
# across an axis), not as BLAS calls (whose summation order and fused multiply-adds depend on the
# library): the compiled row (:func:`_row_kernel`) does the very same operations, so the two give
# the same bits, and a test holds them to it.


def _dot3(a, b) -> float:
    """``a . b`` of two 3-vectors, summed in index order."""
    return float(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])


def _norm3(a) -> float:
    """``|a|`` of a 3-vector."""
    return math.sqrt(_dot3(a, a))


def _across(axis: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``(1 - a a^T) x``: the part of ``x`` across the unit ``axis``."""
    return x - axis * _dot3(axis, x)


def _quad3(inertia: np.ndarray, axis: np.ndarray) -> float:
    """``a^T I a`` of a 3 x 3 matrix, each row's product summed in index order."""
    return _dot3(axis, [_dot3(inertia[i], axis) for i in range(3)])


# --- the support polygon ------------------------------------------------------------------------------


@dataclass(frozen=True)
class SupportPolygon:
    """The wheels in contact and their contact points, counter-clockwise seen from above.

    Attributes:
        wheels: Wheels in contact, in :data:`EDGE_ORDER` order, e.g. ``("FR", "FL", "BL", "BR")``.
        points: World contact points of those wheels, same order, ``(k, 3)`` [m].
        edges: The tip-over axes: edge i joins ``wheels[i]`` and ``wheels[i + 1]`` (the last one
            closes the polygon), e.g. ``("FR-FL", "FL-BL", "BL-BR", "BR-FR")``; with three wheels
            the triangle's edges (``("FR-FL", "FL-BL", "BL-FR")`` without BR); ``()`` with fewer
            than three wheels (no polygon).
    """

    wheels: tuple[str, ...]
    points: np.ndarray
    edges: tuple[str, ...]


def support_polygon(contact_points, in_contact) -> SupportPolygon:
    """The support polygon of the wheels in contact.

    The order :data:`EDGE_ORDER` turns counter-clockwise about the base's up axis: seen from
    above as long as the base is upright (roll and pitch within 90 deg). The measures take the
    inside of the polygon to be to the left of each edge, so for an overturned base (which has
    left its polygon anyway) their signs would not mean stability.

    Args:
        contact_points: World contact points, ``(4, 3)`` [m], rows in :data:`swmr.WHEEL_NAMES`
            order (FR, FL, BR, BL).
        in_contact: Which wheels touch the ground, ``(4,)`` bool, same order.

    Returns:
        :class:`SupportPolygon`, wheels in :data:`EDGE_ORDER` (counter-clockwise) order. With fewer
        than three wheels in contact it has no edges; the measures refuse it.

    Raises:
        ParameterError: A shape is wrong, or a contact point of a wheel in contact is not finite.
    """
    points = np.asarray(contact_points, dtype=float)
    if points.shape != (4, 3):
        raise ParameterError("contact_points", points.shape, "must have shape (4, 3) (FR, FL, BR, BL; x, y, z)")
    flags = np.asarray(in_contact)
    if flags.shape != (4,):
        raise ParameterError("in_contact", flags.shape, "must have shape (4,) (FR, FL, BR, BL)")
    flags = flags.astype(bool)
    wheels = tuple(w for w in EDGE_ORDER if flags[WHEEL_NAMES.index(w)])
    rows = np.array([points[WHEEL_NAMES.index(w)] for w in wheels]).reshape(len(wheels), 3)
    if not np.all(np.isfinite(rows)):
        bad = [w for w, p in zip(wheels, rows) if not np.all(np.isfinite(p))]
        raise ParameterError(f"contact_points[{bad[0]}]", rows[wheels.index(bad[0])].tolist(), "must be finite [m]")
    k = len(wheels)
    edges = tuple(f"{wheels[i]}-{wheels[(i + 1) % k]}" for i in range(k)) if k >= 3 else ()
    return SupportPolygon(wheels=wheels, points=rows, edges=edges)


# --- the net non-support wrench -----------------------------------------------------------------------


@dataclass(frozen=True)
class NetWrench:
    """The net non-support wrench on the robot, at its CM (world frame).

    Attributes:
        force: Gravity + external non-support forces - rate of linear momentum, ``(3,)`` [N].
        moment: External non-support moments - rate of angular momentum, both about the system
            CM, ``(3,)`` [N m].
        com: The system CM, ``(3,)`` [m].
        weight: Total mass times the magnitude of gravity, [N] (the scale of the measures).
    """

    force: np.ndarray
    moment: np.ndarray
    com: np.ndarray
    weight: float


def _state(robot, q, v, a, external_moment):
    model = robot.model
    q, v, a = (np.asarray(x, dtype=float) for x in (q, v, a))
    for name, x, n in (("q", q, model.nq), ("v", v, model.nv), ("a", a, model.nv)):
        if x.shape != (n,):
            raise ParameterError(name, x.shape, f"must have shape ({n},) for robot {robot.params.name!r}")
        if not np.all(np.isfinite(x)):
            raise ParameterError(name, x.tolist(), "must be finite")
    moment = np.asarray(external_moment, dtype=float)
    if moment.shape != (3,) or not np.all(np.isfinite(moment)):
        raise ParameterError("external_moment", moment.tolist(), "must be 3 finite numbers, world frame [N m]")
    return q, v, a, moment


def net_wrench_whole_system(robot, q, v, a, *, external_moment=(0.0, 0.0, 0.0)) -> NetWrench:
    """Path (a): the net non-support wrench from Pinocchio's whole-system centroidal dynamics.

    ``force = M g - dp/dt``, ``moment = -dL_c/dt + external_moment``, with ``p`` and ``L_c`` the
    system's linear momentum and angular momentum about its CM (world-aligned axes), from
    ``pinocchio.computeCentroidalMomentumTimeVariation`` (``data.dhg``) and
    ``pinocchio.centerOfMass``.

    Args:
        robot: From :func:`swmr.build_robot`.
        q, v, a: Pinocchio's configuration ``(nq,)``, velocity and acceleration ``(nv,)``.
        external_moment: Non-support external moment on the base, world [N m]: swmr's course
            keeper heading moment is ``(0, 0, drive_Nn)``. The tire forces and the keeper's FT,
            Ffric act at the contact points: they are the support, not part of this wrench.

    Returns:
        :class:`NetWrench` (world frame, moment about the system CM).
    """
    q, v, a, n_ext = _state(robot, q, v, a, external_moment)
    model = robot.model
    data = model.createData()
    pin.computeCentroidalMomentumTimeVariation(model, data, q, v, a)
    com = np.array(data.com[0])
    mass = float(data.mass[0])
    g = np.array(model.gravity.linear)
    force = mass * g - np.array(data.dhg.linear)
    moment = n_ext - np.array(data.dhg.angular)
    return NetWrench(force=force, moment=moment, com=com, weight=mass * float(np.linalg.norm(g)))


def _body_dalembert(model, data, joint_id: int):
    """Gravity minus inertia of the one body of ``joint_id`` (no subtree), from its kinematics.

    Returns ``(mass, world CM [m], m g - m a_cm [N], -dL/dt about its CM [N m])``; call after
    ``pin.forwardKinematics(model, data, q, v, a)``.
    """
    Y = model.inertias[joint_id]
    oMi = data.oMi[joint_id]
    R = oMi.rotation
    c = np.array(Y.lever)  # CM in the joint frame
    vel, acc = data.v[joint_id], data.a[joint_id]  # spatial, joint frame
    w, alpha = np.array(vel.angular), np.array(acc.angular)
    v_c = np.array(vel.linear) + _cross(w, c)
    a_c = np.array(acc.linear) + _cross(alpha, c) + _cross(w, v_c)  # classical acceleration of the CM
    I_c = np.array(Y.inertia)  # about the CM, joint-frame axes
    dL = I_c @ alpha + _cross(w, I_c @ w)  # Euler: rate of angular momentum about the CM
    g = np.array(model.gravity.linear)
    m = float(Y.mass)
    return m, oMi.act(c), m * g - m * (R @ a_c), -(R @ dL)


def net_wrench_from_base(robot, q, v, a, *, external_moment=(0.0, 0.0, 0.0)) -> NetWrench:
    """Path (b): the net non-support wrench from the sprung base as a free body (the paper's way).

    The bodies below the arms' first joints are the base and the four wheels; the support acts on
    the wheels only, and the suspension forces between base and wheels cancel (third law). So
    the net non-support wrench is the sum of

    - each arm's reaction on the base, ``-W_1 = [-n_1; -f_1]`` about joint 1, from
      :func:`swmr.closed_form.interaction_wrenches` (eqs 18-19: it carries the arm's gravity and
      inertia), moved to the system CM: ``-f_1`` and ``-n_1 + (p_J1 - p_c) x (-f_1)``;
    - the base's and each wheel's own gravity and d'Alembert force ``m g - m a_cm`` (at its CM)
      and ``-dL/dt = -(I alpha + omega x I omega)`` about its CM, from Pinocchio's kinematics of
      that body (``forwardKinematics``; no RNEA of the system);
    - ``external_moment`` (a pure moment).

    The system CM is the mass-weighted mean of the base's, the wheels' and the arm links' CMs
    (the links' from the closed form's direct-path kinematics, eq 7a).

    Args, Returns: as :func:`net_wrench_whole_system`.
    """
    q, v, a, n_ext = _state(robot, q, v, a, external_moment)
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q, v, a)
    g = np.array(model.gravity.linear)

    bodies = [1] + [robot.wheels[w].joint.joint_id for w in WHEEL_NAMES]  # root joint = the base
    parts = [_body_dalembert(model, data, j) for j in bodies]
    base = base_motion_from_pinocchio(q, v, a)
    geoms = robot_arm_geometries(robot)
    motions = [arm_motion_from_pinocchio(ref.idx_q, ref.idx_v, q, v, a) for ref in robot.arms.values()]
    arms = interaction_wrenches(geoms, base, motions, gravity=g)

    mass = sum(m for m, *_ in parts) + sum(float(gm.masses.sum()) for gm in geoms)
    if abs(mass - robot.total_mass) > 1e-9 * robot.total_mass:  # a body neither base, wheel nor arm link
        raise ParameterError(
            "robot", robot.params.name,
            f"has bodies that are not the base, a wheel or an arm link: they weigh {robot.total_mass - mass:.6g} kg "
            "(path (b) knows only those)",
        )  # fmt: skip
    first = sum(m * x for m, x, *_ in parts) + sum(gm.masses @ w.kinematics.R_C for gm, w in zip(geoms, arms))
    com = first / mass

    force = sum(f for *_, f, _ in parts) - sum(w.f[0] for w in arms)
    moment = n_ext + sum(_cross(x - com, f) + n for _, x, f, n in parts)
    moment = moment + sum(-w.n[0] + _cross(w.kinematics.joints[0] - com, -w.f[0]) for w in arms)
    return NetWrench(force=np.asarray(force), moment=np.asarray(moment), com=com,
                     weight=mass * float(np.linalg.norm(g)))  # fmt: skip


# --- per-edge geometry --------------------------------------------------------------------------------


def _check_defined(polygon: SupportPolygon, wrench: NetWrench) -> None:
    if len(polygon.wheels) < 3:
        raise StabilityUndefined(
            f"only {len(polygon.wheels)} wheels in contact ({', '.join(polygon.wheels) or 'none'}): the robot "
            "is tipping or airborne, there is no support polygon (a measure needs at least 3 contacts)"
        )
    f = _norm3(wrench.force)
    if not f > ZERO_FORCE_FRACTION * wrench.weight:
        raise StabilityUndefined(
            f"the net non-support force is zero (|f| = {f:.3g} N, weight {wrench.weight:.6g} N): the robot is "
            "in free fall, nothing presses it on the ground"
        )


def _edges(polygon: SupportPolygon):
    """Per edge: ``(name, p_i [m], unit axis a_i)``, edge i from point i to point i + 1."""
    out = []
    k = len(polygon.wheels)
    for i, name in enumerate(polygon.edges):
        p, p_next = polygon.points[i], polygon.points[(i + 1) % k]
        axis = p_next - p
        length = _norm3(axis)
        if length == 0.0:
            raise StabilityUndefined(f"edge {name} has zero length: its two contact points coincide at {p.tolist()}")
        out.append((name, p, axis / length))
    return out


def _support_moment(p_i, axis, wrench: NetWrench) -> float:
    """Moment of the net wrench about the edge through ``p_i`` along ``axis``, positive = stable.

    ``-a_i . ((p_c - p_i) x f + n)``: positive when it turns the robot about the edge towards the
    polygon's inside (the left of ``a_i``), i.e. presses the robot onto its other wheels.
    """
    return -_dot3(axis, _cross(wrench.com - p_i, wrench.force) + wrench.moment)


def _argmin(values: dict[str, float]) -> tuple[float, str]:
    edge = min(values, key=values.__getitem__)  # first edge in polygon order on a tie
    return values[edge], edge


# --- the measures -------------------------------------------------------------------------------------


def force_angle_per_edge(polygon: SupportPolygon, wrench: NetWrench) -> dict[str, float]:
    """The force-angle measure ``beta_i`` of each edge (see :func:`force_angle`), [rad N m]."""
    _check_defined(polygon, wrench)
    out = {}
    for name, p_i, axis in _edges(polygon):
        l_i = _across(axis, p_i - wrench.com)  # tip-over axis normal: from the CM to the axis, across it
        l_norm = _norm3(l_i)
        if l_norm == 0.0:
            raise StabilityUndefined(f"the system CM {wrench.com.tolist()} lies on the tip-over axis {name}")
        l_hat = l_i / l_norm
        f_i = _across(axis, wrench.force)  # the force's part that can turn the robot about the axis
        n_i = _dot3(axis, wrench.moment) * axis  # the moment's part along the axis
        f_star = f_i + _cross(l_hat, n_i) / l_norm  # the equivalent force (couple replaced)
        f_norm = _norm3(f_star)
        # signed angle from f* to l about the axis: positive when f* passes inside the polygon
        theta = math.atan2(-_dot3(axis, _cross(f_star, l_hat)), _dot3(f_star, l_hat))
        # from the axis to the line of f*
        d_i = -l_i + (_dot3(l_i, f_star) / (f_norm * f_norm)) * f_star if f_norm > 0.0 else -l_i
        out[name] = theta * _norm3(d_i) * f_norm
    return out


def force_angle(polygon: SupportPolygon, wrench: NetWrench) -> tuple[float, str]:
    """The force-angle stability measure and its critical edge, [rad N m].

    Source: E. G. Papadopoulos and D. A. Rey, "A new measure of tipover stability margin for
    mobile manipulators", IEEE ICRA 1996 (Minneapolis); and, with the same definitions, "The
    force-angle measure of tipover stability margin for mobile manipulators", Vehicle System
    Dynamics 33(1):29-48, 2000. For each tip-over axis i (unit ``a_i``, through ``p_i``)::

        l_i     = (1 - a_i a_i^T)(p_i - p_c)               tip-over axis normal
        f_i     = (1 - a_i a_i^T) f,  n_i = (a_i a_i^T) n  parts of the net wrench that tip about i
        f_i*    = f_i + (l_i/|l_i| x n_i) / |l_i|           moment replaced by an equivalent couple
        theta_i = sigma_i acos(f_i*^ . l_i^)                sigma_i = +1 when f_i* passes inside
        d_i     = -l_i + (l_i . f_i*^) f_i*^                from the axis to the line of f_i*
        beta    = min_i theta_i |d_i| |f_i*|

    Choices made here: the ``|d_i|`` factor (which makes the measure sensitive to the CM height)
    is included as in the journal version and in the open implementation hector_stability_metrics
    (TU Darmstadt, ``force_angle_stability_measure.h``, which cites the 1996 paper); I could not
    read the 1996 text to confirm that it already carries it. The sign ``sigma_i`` is taken as
    the signed angle ``atan2`` about ``a_i`` (equal to ``sigma_i acos(...)``, better conditioned
    near 0), for this module's counter-clockwise edges. No normalisation: ``beta`` is in
    [rad N m]; with ``theta_i |d_i| |f_i*| = theta_i |M_i|`` it is the edge's support moment
    times its angle.

    Args:
        polygon: From :func:`support_polygon`.
        wrench: From :func:`net_wrench_whole_system` or :func:`net_wrench_from_base`.

    Returns:
        ``(beta, edge)``: the smallest ``beta_i`` and the name of its edge.

    Raises:
        StabilityUndefined: Fewer than three contacts, zero net force, or the CM on an axis.
    """
    return _argmin(force_angle_per_edge(polygon, wrench))


def _inertia_about_axes(robot, q, edges) -> dict[str, float]:
    """The whole robot's moment of inertia about each edge line, [kg m^2] (parallel axes)."""
    model = robot.model
    data = model.createData()
    pin.ccrba(model, data, np.asarray(q, dtype=float), np.zeros(model.nv))
    I_c = np.array(data.Ig.inertia)  # about the system CM, world-aligned axes
    mass = float(data.Ig.mass)
    com = np.array(data.com[0])
    out = {}
    for name, p_i, axis in edges:
        r = _across(axis, com - p_i)  # CM's distance vector from the axis
        out[name] = _quad3(I_c, axis) + mass * _dot3(r, r)
    return out


def moment_height(polygon: SupportPolygon, wrench: NetWrench, robot, q) -> tuple[float, str]:
    """The moment-height stability measure (MHS) and its critical edge, [N m / (kg m^2)] = [rad/s^2].

    Source: S. A. A. Moosavian and K. Alipour, "Moment-height tip-over measure for stability
    analysis of mobile robotic systems", IEEE/RSJ IROS 2006, Beijing (doi 10.1109/IROS.2006.282270). Implemented as::

        alpha = min_i  sigma_i |M_i| / I_i

    with ``M_i`` the moment of the net non-support wrench about tip-over axis i (its component
    along the axis, :func:`support_moment_margins`), ``sigma_i = +1`` when it turns the robot
    onto its polygon and ``-1`` when it turns it off, and ``I_i`` the whole system's moment of
    inertia about axis i. ``I_i`` is the "height" part: it grows with the CM's height above the
    edge, so a taller robot gets a smaller value for the same moment (less stable), as the
    measure intends. ``sigma_i |M_i| / I_i`` is the angular acceleration about the edge with
    which the moment would hold the robot on its polygon.

    Said plainly: the search tool gave the paper's front page but not its equations. The form
    above, with the inverse of the inertia, is our reading of the measure's idea (moment, and
    height through the inertia about the edge); not checked against the printed equation. If the
    paper normalises it differently, the sign, the zero crossing and the critical edge are the
    same; compare MHS values only with MHS values. ``I_i`` is Pinocchio's composite inertia at
    ``q`` (``ccrba``), moved from the system CM to the axis.

    Args:
        polygon: From :func:`support_polygon`.
        wrench: From :func:`net_wrench_whole_system` or :func:`net_wrench_from_base`.
        robot, q: The robot and its configuration (for ``I_i``).

    Returns:
        ``(alpha, edge)``.

    Raises:
        StabilityUndefined: Fewer than three contacts or zero net force.
    """
    _check_defined(polygon, wrench)
    edges = _edges(polygon)
    inertia = _inertia_about_axes(robot, q, edges)
    return _argmin({name: _support_moment(p, axis, wrench) / inertia[name] for name, p, axis in edges})


def edge_half_dimension(robot, edge: str) -> float:
    """Half the robot's track or wheelbase that belongs to ``edge``, [m].

    Half the distance, in the base's xy plane of the design wheel layout
    (``params.wheel.positions``), from the edge's line to the wheel farthest from it: half the
    track for a side edge (``FL-BL``, ``BR-FR``), half the wheelbase for a front or rear edge
    (``FR-FL``, ``BL-BR``), half the rectangle's altitude for a diagonal of a three-wheel
    polygon. A constant of the robot, so the normalised margin moves only with the wrench.
    """
    names = edge.split("-")
    if len(names) != 2 or any(n not in WHEEL_NAMES for n in names) or names[0] == names[1]:
        raise ParameterError("edge", edge, f"must be two different wheels of {WHEEL_NAMES} joined by '-'")
    return _half_dimension(tuple(tuple(p) for p in robot.params.wheel.positions), names[0], names[1])


@lru_cache(maxsize=64)
def _half_dimension(positions, first: str, second: str) -> float:
    xy = {w: np.array(p[:2], dtype=float) for w, p in zip(WHEEL_NAMES, positions)}
    a, b = xy[first], xy[second]
    u = (b - a) / np.linalg.norm(b - a)
    dist = [abs(float(u[0] * (p - a)[1] - u[1] * (p - a)[0])) for p in xy.values()]
    return 0.5 * max(dist)


def support_moment_margins(polygon: SupportPolygon, wrench: NetWrench, robot) -> dict[str, tuple[float, float]]:
    """The support moment of each edge, in [N m] and normalised.

    For edge i (through ``p_i``, unit axis ``a_i`` counter-clockwise)::

        M_i = -a_i . ((p_c - p_i) x f + n)          [N m], > 0: turns the robot onto the polygon
        m_i = M_i / (weight * h_i)                  h_i: :func:`edge_half_dimension`

    At rest on level ground ``M_i`` is the weight times the CM's horizontal distance inside the
    edge, so ``m_i`` is 1 with the CM midway between the edge and the opposite one, 0 with the CM
    over the edge (the onset of tip-over), negative beyond. No paper is needed to read it.

    Returns:
        ``{edge: (M_i [N m], m_i [-])}`` in polygon order.

    Raises:
        StabilityUndefined: Fewer than three contacts or zero net force.
    """
    _check_defined(polygon, wrench)
    out = {}
    for name, p, axis in _edges(polygon):
        M = _support_moment(p, axis, wrench)
        out[name] = (M, M / (wrench.weight * edge_half_dimension(robot, name)))
    return out


# --- one row of the data contract --------------------------------------------------------------------


MEASURE_COLUMNS: tuple[str, ...] = ("stab_fa", "stab_mhs", "stab_margin")
"""The columns of the three measures (positive stable, 0 onset, negative beyond; NaN undefined)."""

STABILITY_COLUMNS: dict[str, str] = {
    "stab_fa": "[rad N m] force-angle measure (Papadopoulos and Rey 1996), > 0 stable, 0 onset of tip-over; NaN: undefined",
    "stab_mhs": "[rad/s^2] moment-height measure (Moosavian and Alipour 2006): support moment / inertia about the edge, > 0 stable, 0 onset; NaN: undefined",
    "stab_margin": "[-] smallest support moment over the edges / (weight * half track or wheelbase), 1 centred, 0 onset; NaN: undefined",
    "stab_edge": "edge of stab_margin, e.g. FL-BL; empty where undefined",
    "wheels_in_contact": "[-] number of wheels with tire force > 0",
}


def stability_row_reference(robot, q, v, a, contact_points, tire_forces, *, external_moment=(0.0, 0.0, 0.0)) -> dict:
    """The stability columns of one sample: the readable reference of :func:`stability_row`.

    The net wrench is path (a) (:func:`net_wrench_whole_system`); a wheel is in contact when its
    tire force is > 0.

    Args:
        robot, q, v, a, external_moment: As :func:`net_wrench_whole_system`.
        contact_points: World contact points, ``(4, 3)`` [m], FR, FL, BR, BL.
        tire_forces: Tire forces, ``(4,)`` [N], same order.

    Returns:
        A dict, one value per column of :data:`STABILITY_COLUMNS`,
        ``{"stab_fa": float, "stab_mhs": float, "stab_margin": float, "stab_edge": str,
        "wheels_in_contact": int}``. Where the measures are undefined
        (fewer than three wheels in contact: tipping or airborne; or zero net force: free fall)
        the three ``stab_`` values are NaN and ``stab_edge`` is ``""``.

    Raises:
        ParameterError: A tire force is not finite, or a shape is wrong.
    """
    tire = np.asarray(tire_forces, dtype=float)
    if tire.shape != (4,) or not np.all(np.isfinite(tire)):
        raise ParameterError("tire_forces", tire.tolist(), "must be 4 finite numbers (FR, FL, BR, BL) [N]")
    in_contact = tire > 0.0
    row = {"stab_fa": math.nan, "stab_mhs": math.nan, "stab_margin": math.nan, "stab_edge": "",
           "wheels_in_contact": int(in_contact.sum())}  # fmt: skip
    polygon = support_polygon(contact_points, in_contact)
    wrench = net_wrench_whole_system(robot, q, v, a, external_moment=external_moment)
    try:
        margins = support_moment_margins(polygon, wrench, robot)
        fa, _ = force_angle(polygon, wrench)
        mhs, _ = moment_height(polygon, wrench, robot, q)
    except StabilityUndefined:
        return row
    edge = min(margins, key=lambda e: margins[e][1])
    row.update(stab_fa=fa, stab_mhs=mhs, stab_margin=margins[edge][1], stab_edge=edge)
    return row


# --- the same row, fast: one Pinocchio call and one compiled kernel ----------------------------------

# The polygon's wheels in EDGE_ORDER, as indices into WHEEL_NAMES (FR, FL, BR, BL)
_ORDER = tuple(WHEEL_NAMES.index(w) for w in EDGE_ORDER)
# Edge codes of the kernel: first wheel * 4 + second wheel (WHEEL_NAMES indices), to its name
_EDGE_NAME = {4 * i + j: f"{WHEEL_NAMES[i]}-{WHEEL_NAMES[j]}" for i in range(4) for j in range(4) if i != j}
_OK, _UNDEFINED, _REFERENCE = 0, 1, 2  # the kernel's status: values / NaN row / ask the reference


def _row_kernel(q, v, a, points, tire, ext, dhg, com, com_i, inertia, consts):
    """The stability measures of one sample from its centroidal quantities (numba, compiled by
    :func:`_compiled_kernel`; plain Python here).

    The same operations, in the same order, as :func:`support_moment_margins`,
    :func:`force_angle_per_edge` and :func:`moment_height` (with :func:`_dot3`, :func:`_across`,
    :func:`_quad3`), on plain arrays.

    Args:
        q, v, a: The state, only checked to be finite.
        points: Contact points ``(4, 3)`` [m], rows FR, FL, BR, BL.
        tire: Tire forces ``(4,)`` [N], same order; > 0 is in contact.
        ext: External non-support moment ``(3,)`` [N m].
        dhg: Pinocchio's ``data.dhg`` ``[dp/dt [N]; dL_c/dt [N m]]`` (world axes, about the CM).
        com: The system CM ``(3,)`` [m], from ``computeCentroidalMomentumTimeVariation`` (the wrench's).
        com_i, inertia: The system CM ``(3,)`` [m] and its rotational inertia about it, world axes,
            ``(3, 3)`` [kg m^2], from ``ccrba`` (the moment-height measure's, as the reference).
        consts: ``[mass [kg], gravity (3) [m/s^2], weight [N], half dimension of edge i-j at
            5 + 4 i + j (16) [m]]``.

    Returns:
        ``(status, stab_fa, stab_mhs, stab_margin, edge code, wheels in contact)``; status
        ``_UNDEFINED``: fewer than three wheels in contact, zero net force, a zero-length edge or
        the CM on an axis (the NaN row); ``_REFERENCE``: a non-finite input or result (the
        reference says what is wrong, or computes what it computes).
    """
    nan = math.nan
    n = 0
    for i in range(4):
        if not math.isfinite(tire[i]):
            return _REFERENCE, nan, nan, nan, -1, n
        if tire[i] > 0.0:
            n += 1
    for x in (q, v, a):
        for i in range(x.shape[0]):
            if not math.isfinite(x[i]):
                return _REFERENCE, nan, nan, nan, -1, n
    for i in range(3):
        if not (math.isfinite(ext[i]) and math.isfinite(com[i]) and math.isfinite(com_i[i])
                and math.isfinite(dhg[i]) and math.isfinite(dhg[3 + i])):
            return _REFERENCE, nan, nan, nan, -1, n
        for j in range(3):
            if not math.isfinite(inertia[i, j]):
                return _REFERENCE, nan, nan, nan, -1, n
    wheels = np.empty(4, np.int64)  # the polygon, counter-clockwise
    k = 0
    for w in _ORDER:
        if tire[w] > 0.0:
            for j in range(3):
                if not math.isfinite(points[w, j]):
                    return _REFERENCE, nan, nan, nan, -1, n
            wheels[k] = w
            k += 1
    if k < 3:
        return _UNDEFINED, nan, nan, nan, -1, n
    mass, weight = consts[0], consts[4]
    fx, fy, fz = mass * consts[1] - dhg[0], mass * consts[2] - dhg[1], mass * consts[3] - dhg[2]
    nx, ny, nz = ext[0] - dhg[3], ext[1] - dhg[4], ext[2] - dhg[5]
    cx, cy, cz = com[0], com[1], com[2]
    if not math.sqrt(fx * fx + fy * fy + fz * fz) > ZERO_FORCE_FRACTION * weight:
        return _UNDEFINED, nan, nan, nan, -1, n
    fa = mhs = margin = math.inf
    edge = -1
    for e in range(k):
        i, j = wheels[e], wheels[(e + 1) % k]
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        ux, uy, uz = points[j, 0] - px, points[j, 1] - py, points[j, 2] - pz
        length = math.sqrt(ux * ux + uy * uy + uz * uz)
        if length == 0.0:
            return _UNDEFINED, nan, nan, nan, -1, n
        ux, uy, uz = ux / length, uy / length, uz / length
        # the support moment M about the edge (_support_moment) and the margin M / (weight h)
        rx, ry, rz = cx - px, cy - py, cz - pz
        wx, wy, wz = ry * fz - rz * fy + nx, rz * fx - rx * fz + ny, rx * fy - ry * fx + nz
        M = -(ux * wx + uy * wy + uz * wz)
        m = M / (weight * consts[5 + 4 * i + j])
        if m < margin:
            margin, edge = m, 4 * i + j
        # the force angle (force_angle_per_edge)
        xx, xy, xz = px - cx, py - cy, pz - cz
        s = ux * xx + uy * xy + uz * xz
        lx, ly, lz = xx - ux * s, xy - uy * s, xz - uz * s
        l_norm = math.sqrt(lx * lx + ly * ly + lz * lz)
        if l_norm == 0.0:
            return _UNDEFINED, nan, nan, nan, -1, n
        hx, hy, hz = lx / l_norm, ly / l_norm, lz / l_norm
        s = ux * fx + uy * fy + uz * fz
        gx, gy, gz = fx - ux * s, fy - uy * s, fz - uz * s
        s = ux * nx + uy * ny + uz * nz
        mx, my, mz = s * ux, s * uy, s * uz
        sx = gx + (hy * mz - hz * my) / l_norm
        sy = gy + (hz * mx - hx * mz) / l_norm
        sz = gz + (hx * my - hy * mx) / l_norm
        f_norm = math.sqrt(sx * sx + sy * sy + sz * sz)
        theta = math.atan2(-(ux * (sy * hz - sz * hy) + uy * (sz * hx - sx * hz) + uz * (sx * hy - sy * hx)),
                           sx * hx + sy * hy + sz * hz)
        if f_norm > 0.0:
            s = (lx * sx + ly * sy + lz * sz) / (f_norm * f_norm)
            dx, dy, dz = -lx + s * sx, -ly + s * sy, -lz + s * sz
        else:
            dx, dy, dz = -lx, -ly, -lz
        beta = theta * math.sqrt(dx * dx + dy * dy + dz * dz) * f_norm
        fa = min(fa, beta)
        # the moment-height measure (moment_height, _inertia_about_axes)
        rx, ry, rz = com_i[0] - px, com_i[1] - py, com_i[2] - pz
        s = ux * rx + uy * ry + uz * rz
        rx, ry, rz = rx - ux * s, ry - uy * s, rz - uz * s
        Iu0 = inertia[0, 0] * ux + inertia[0, 1] * uy + inertia[0, 2] * uz
        Iu1 = inertia[1, 0] * ux + inertia[1, 1] * uy + inertia[1, 2] * uz
        Iu2 = inertia[2, 0] * ux + inertia[2, 1] * uy + inertia[2, 2] * uz
        alpha = M / ((ux * Iu0 + uy * Iu1 + uz * Iu2) + mass * (rx * rx + ry * ry + rz * rz))
        mhs = min(mhs, alpha)
    if not (math.isfinite(fa) and math.isfinite(mhs) and math.isfinite(margin)):
        return _REFERENCE, nan, nan, nan, -1, n
    return _OK, fa, mhs, margin, edge, n


_KERNEL = None


def _compiled_kernel():
    """:func:`_row_kernel` compiled by numba (cached in ``__pycache__``; numba is imported on the
    first row, not with swmr)."""
    global _KERNEL
    if _KERNEL is None:
        import numba

        _KERNEL = numba.njit(cache=True)(_row_kernel)
    return _KERNEL


class _RowCache:
    """Per robot (and thread): a Pinocchio ``Data`` for each of the two calls, views of their
    results, and the kernel's constants."""

    def __init__(self, robot):
        model = self.model = robot.model
        self.data = model.createData()
        self.nq, self.nv = (model.nq,), (model.nv,)
        z = np.zeros(model.nv)
        pin.computeCentroidalMomentumTimeVariation(model, self.data, pin.neutral(model), z, z)
        self.dhg = self.data.dhg.np  # views into the Data: the next call's values show through
        self.com = self.data.com[0]
        self.data_i = model.createData()  # ccrba's (its CM differs from the other call's by rounding)
        pin.ccrba(model, self.data_i, pin.neutral(model), z)
        self.com_i = self.data_i.com[0]
        mass = float(self.data.mass[0])
        g = np.array(model.gravity.linear)
        half = np.zeros(16)
        for i, first in enumerate(WHEEL_NAMES):
            for j, second in enumerate(WHEEL_NAMES):
                if i != j:
                    half[4 * i + j] = edge_half_dimension(robot, f"{first}-{second}")
        self.consts = np.concatenate(([mass], g, [mass * float(np.linalg.norm(g))], half))
        self.ext = np.zeros(3)  # stability_values' external moment (0, 0, Nn)
        self.kernel = _compiled_kernel()


_CACHES = threading.local()


def _row_cache(robot) -> _RowCache:
    caches = getattr(_CACHES, "robots", None)
    if caches is None:
        caches = _CACHES.robots = weakref.WeakKeyDictionary()
    cache = caches.get(robot)
    if cache is None or cache.model is not robot.model:
        cache = caches[robot] = _RowCache(robot)
    return cache


def _nan_row(n: int) -> dict:
    return {"stab_fa": math.nan, "stab_mhs": math.nan, "stab_margin": math.nan, "stab_edge": "", "wheels_in_contact": n}


def stability_row(robot, q, v, a, contact_points, tire_forces, *, external_moment=(0.0, 0.0, 0.0)) -> dict:
    """The stability columns of one sample (the recorder's, every output sample).

    The numbers of :func:`stability_row_reference`, to the bit, computed with the two Pinocchio
    calls the reference makes (``computeCentroidalMomentumTimeVariation``: the CM and the momentum
    rate; ``ccrba``: the inertia about the CM), each on a ``Data`` kept per robot, and one compiled
    kernel (:func:`_row_kernel`) instead of the measures' objects and their per-call ``Data``. Any
    input the kernel does not take as it stands (a wrong shape, a non-finite value) goes to the
    reference, which names the problem.

    Args, Returns, Raises: as :func:`stability_row_reference`.
    """
    cache = _row_cache(robot)
    as_c = np.ascontiguousarray  # the kernel's one signature: C-contiguous float64
    q, v, a = as_c(q, dtype=float), as_c(v, dtype=float), as_c(a, dtype=float)
    points, tire = as_c(contact_points, dtype=float), as_c(tire_forces, dtype=float)
    ext = as_c(external_moment, dtype=float)
    if (q.shape == cache.nq and v.shape == cache.nv and a.shape == cache.nv and points.shape == (4, 3)
            and tire.shape == (4,) and ext.shape == (3,)):  # fmt: skip
        pin.computeCentroidalMomentumTimeVariation(cache.model, cache.data, q, v, a)
        pin.ccrba(cache.model, cache.data_i, q, v)  # Ig does not depend on v
        status, fa, mhs, margin, edge, n = cache.kernel(
            q, v, a, points, tire, ext, cache.dhg, cache.com, cache.com_i, cache.data_i.Ig.inertia, cache.consts
        )
        if status == _OK:
            return {"stab_fa": fa, "stab_mhs": mhs, "stab_margin": margin, "stab_edge": _EDGE_NAME[edge],
                    "wheels_in_contact": n}  # fmt: skip
        if status == _UNDEFINED:
            return _nan_row(n)
    return stability_row_reference(robot, q, v, a, points, tire, external_moment=external_moment)


EDGE_VALUES: tuple[str, ...] = ("",) + tuple(f"{a}-{b}" for a in EDGE_ORDER for b in EDGE_ORDER if a != b)
"""Every value of ``stab_edge``, in the order of its codes in the result files (the table
``swmr.result_writer.TEXT_COLUMNS["stab_edge"]``): "" (undefined), then two wheels ``"A-B"``."""

_EDGE_VALUE_CODE = {name: float(k) for k, name in enumerate(EDGE_VALUES)}
_EDGE_CODE = {code: _EDGE_VALUE_CODE[name] for code, name in _EDGE_NAME.items()}  # kernel's -> the files'


def stability_values(robot, q, v, a, contact_points, tire_forces, heading_moment: float = 0.0) -> np.ndarray:
    """The stability block of a recorded sample, as the recorder stores it.

    ``[stab_fa, stab_mhs, stab_margin, stab_edge code, wheels_in_contact]`` (floats; the edge as
    its index in :data:`EDGE_VALUES`, 0 for ""), the numbers of :func:`stability_row` with
    ``external_moment = (0, 0, heading_moment)``, without the dictionary and the text. A state,
    acceleration or tire force that is not finite (the last sample of a diverging run) gives the
    NaN measures, code 0 and the count of the finite positive tire forces, as
    ``swmr.simulate``'s recorder writes it.

    Args:
        robot, q, v, a, contact_points, tire_forces: As :func:`stability_row`.
        heading_moment: The course keeper's heading moment ``Nn`` about world z [N m].

    Raises:
        ParameterError: A wrong shape, or a contact point of a loaded wheel that is not finite.
    """
    cache = _row_cache(robot)
    as_c = np.ascontiguousarray
    q, v, a = as_c(q, dtype=float), as_c(v, dtype=float), as_c(a, dtype=float)
    points, tire = as_c(contact_points, dtype=float), as_c(tire_forces, dtype=float)
    ext = cache.ext
    ext[2] = heading_moment
    if q.shape == cache.nq and v.shape == cache.nv and a.shape == cache.nv and points.shape == (4, 3) and tire.shape == (4,):
        pin.computeCentroidalMomentumTimeVariation(cache.model, cache.data, q, v, a)
        pin.ccrba(cache.model, cache.data_i, q, v)
        status, fa, mhs, margin, edge, n = cache.kernel(
            q, v, a, points, tire, ext, cache.dhg, cache.com, cache.com_i, cache.data_i.Ig.inertia, cache.consts
        )
        if status == _OK:
            return np.array((fa, mhs, margin, _EDGE_CODE[edge], n), dtype=float)
        if status == _UNDEFINED:
            return np.array((math.nan, math.nan, math.nan, 0.0, n), dtype=float)
        if not (np.isfinite(q).all() and np.isfinite(v).all() and np.isfinite(a).all() and np.isfinite(tire).all()):
            return np.array((math.nan, math.nan, math.nan, 0.0, float(np.sum(tire > 0.0))))
    row = stability_row_reference(robot, q, v, a, points, tire, external_moment=(0.0, 0.0, float(heading_moment)))
    return np.array((row["stab_fa"], row["stab_mhs"], row["stab_margin"], _EDGE_VALUE_CODE[row["stab_edge"]],
                     row["wheels_in_contact"]), dtype=float)  # fmt: skip


__all__ = (
    "EDGE_ORDER",
    "EDGE_VALUES",
    "MEASURE_COLUMNS",
    "STABILITY_COLUMNS",
    "NetWrench",
    "SupportPolygon",
    "edge_half_dimension",
    "force_angle",
    "force_angle_per_edge",
    "moment_height",
    "net_wrench_from_base",
    "net_wrench_whole_system",
    "stability_row",
    "stability_row_reference",
    "stability_values",
    "support_moment_margins",
    "support_polygon",
)
