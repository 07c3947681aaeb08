"""Robot parameters: frozen dataclasses in SI units that check themselves.

Axes of the base frame: x forward, y to the left, z up, origin at the base CM.
Wheels are named FR, FL, BR, BL (front/back, right/left); the right side is -y.

Every value that the paper (Alipour, Moosavian & Bahramzadeh 2008, section 3)
does not give is marked ``# assumption`` where :data:`PAPER` is built.

Invalid values raise :class:`swmr.errors.ParameterError` (a ``ValueError``)
whose message names the field, e.g. ``link_masses[2] = -688.0 must be > 0 [kg]``.
Use :func:`with_value` to change one nested field of a :class:`RobotParams`;
its errors carry the full path (``arms[1].link_masses[2]``).
"""

from __future__ import annotations

import dataclasses
import enum
import math
import re
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from swmr import limits, validate
from swmr.errors import ParameterError

WHEEL_NAMES: tuple[str, str, str, str] = ("FR", "FL", "BR", "BL")

Vec3 = tuple[float, float, float]


class JointType(enum.Enum):
    """Kind of an arm joint."""

    REVOLUTE = "revolute"
    PRISMATIC = "prismatic"


# --- validation helpers ---------------------------------------------------------------------------


def _finite(name: str, value: Any, unit: str = "") -> float:
    return validate.finite(name, value, unit)


def _positive(name: str, value: Any, unit: str) -> float:
    return validate.positive(name, value, unit)


def _non_negative(name: str, value: Any, unit: str) -> float:
    return validate.non_negative(name, value, unit)


def _vec(name: str, value: Any, n: int, unit: str) -> tuple[float, ...]:
    try:
        if isinstance(value, (str, bytes, dict)) or validate.is_number(value):
            raise TypeError
        length = len(value)
    except TypeError:
        raise ParameterError(name, value, f"must be a sequence of {n} numbers {unit}") from None
    if length != n:
        raise ParameterError(name, value, f"must have {n} entries, got {length} {unit}")
    return tuple(_finite(f"{name}[{i}]", x, unit) for i, x in enumerate(tuple(value)))


def _unit_vec(name: str, value: Any) -> Vec3:
    v = _vec(name, value, 3, "[-]")
    norm = math.sqrt(sum(x * x for x in v))
    if norm < 1e-12:
        raise ParameterError(name, value, "must be a non-zero direction [-]")
    return tuple(x / norm for x in v)  # type: ignore[return-value]


def _seq(name: str, value: Any, n: int | None = None, *, max_len: int | None = None, why: str = "") -> tuple:
    """``value`` as a tuple, refused unless it is a sequence of ``n`` entries (or of at most
    ``max_len``, ``why`` saying why: checked with ``len`` before the entries are copied)."""
    if isinstance(value, (str, bytes, dict)) or validate.is_number(value):
        raise ParameterError(name, value, "must be a sequence")
    try:
        length = len(value)
    except TypeError:
        raise ParameterError(name, value, "must be a sequence") from None
    if max_len is not None and length > max_len:
        raise ParameterError(name, f"{length} entries", f"has more than {max_len} entries{why}")
    if n is not None and length != n:
        raise ParameterError(name, value, f"must have {n} entries, got {length}")
    try:
        return tuple(value)
    except TypeError:
        raise ParameterError(name, value, "must be a sequence") from None


def _inertia(name: str, value: Any) -> tuple[Vec3, Vec3, Vec3]:
    """A 3x3 symmetric positive-definite inertia satisfying the triangle inequality."""
    rows = _seq(name, value, 3)
    mat = tuple(_vec(f"{name}[{i}]", row, 3, "[kg m^2]") for i, row in enumerate(rows))
    a = np.array(mat)
    if not np.allclose(a, a.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(a).max())):
        raise ParameterError(name, value, "must be symmetric [kg m^2]")
    eig = np.linalg.eigvalsh(a)
    if eig[0] <= 0.0:
        raise ParameterError(name, value, "must be positive definite [kg m^2]")
    if eig[0] + eig[1] < eig[2] * (1 - 1e-12):
        raise ParameterError(name, value, "principal moments must satisfy the triangle inequality")
    return mat  # type: ignore[return-value]


def _box_inertia(mass: float, size: Sequence[float]) -> tuple[Vec3, Vec3, Vec3]:
    a, b, c = size
    return (
        (mass * (b * b + c * c) / 12.0, 0.0, 0.0),
        (0.0, mass * (a * a + c * c) / 12.0, 0.0),
        (0.0, 0.0, mass * (a * a + b * b) / 12.0),
    )


def _cylinder_inertia(mass: float, radius: float, length: float, axis: Sequence[float]):
    """Solid cylinder about its CM, symmetry axis ``axis`` (unit vector)."""
    d = np.asarray(axis, dtype=float)
    i_axial = 0.5 * mass * radius**2
    i_trans = mass * (3.0 * radius**2 + length**2) / 12.0
    mat = i_trans * (np.eye(3) - np.outer(d, d)) + i_axial * np.outer(d, d)
    return tuple(tuple(float(x) for x in row) for row in mat)


_ARM_JOINTS_WHY = (
    f" (swmr.limits.MAX_ARM_JOINTS: a model of nv DOF needs {limits.PIN_DATA_BYTES_PER_NV3} nv^3 bytes "
    f"per pinocchio.Data, and nv is at most {limits.MAX_DOF})"
)


# --- the parameter classes ------------------------------------------------------------------------


@dataclass(frozen=True)
class BaseParams:
    """The sprung base (the platform), a rigid box.

    Attributes:
        mass: Sprung mass, in [kg].
        size: Box dimensions along the base x, y, z axes, in [m]; used for the
            default inertia and for the visual.
        inertia: Inertia about the CM in the base frame, 3x3 in [kg m^2];
            None derives it from a solid box of ``mass`` and ``size``.
    """

    mass: float = 18_000.0
    size: Vec3 = (6.0, 3.0, 1.0)
    inertia: tuple[Vec3, Vec3, Vec3] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass", _positive("mass", self.mass, "[kg]"))
        size = _vec("size", self.size, 3, "[m]")
        for i, s in enumerate(size):
            _positive(f"size[{i}]", s, "[m]")
        object.__setattr__(self, "size", size)
        if self.inertia is not None:
            object.__setattr__(self, "inertia", _inertia("inertia", self.inertia))

    @property
    def inertia_matrix(self) -> np.ndarray:
        """Inertia about the CM, base frame, shape ``(3, 3)`` in [kg m^2]."""
        return np.array(self.inertia if self.inertia is not None else _box_inertia(self.mass, self.size))


@dataclass(frozen=True)
class WheelParams:
    """The four unsprung wheels, each a rigid cylinder on a suspension slider.

    Attributes:
        mass: Unsprung mass of one wheel, in [kg].
        radius: Tire radius, in [m]: the contact point is ``radius`` below the centre.
        width: Tire width, in [m] (inertia and visual only).
        positions: Wheel-centre positions relative to the base CM, base frame, at
            zero suspension travel, in [m], in the order FR, FL, BR, BL.
    """

    mass: float = 100.0
    radius: float = 0.5
    width: float = 0.4
    positions: tuple[Vec3, Vec3, Vec3, Vec3] = (
        (2.0, -1.7, -0.8),
        (2.0, 1.7, -0.8),
        (-2.0, -1.7, -0.8),
        (-2.0, 1.7, -0.8),
    )

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass", _positive("mass", self.mass, "[kg]"))
        object.__setattr__(self, "radius", _positive("radius", self.radius, "[m]"))
        object.__setattr__(self, "width", _positive("width", self.width, "[m]"))
        rows = _seq("positions", self.positions, 4)
        object.__setattr__(
            self, "positions", tuple(_vec(f"positions[{i}]", p, 3, "[m]") for i, p in enumerate(rows))
        )

    def position(self, wheel: str) -> np.ndarray:
        """Centre of ``wheel`` (one of FR, FL, BR, BL) relative to the base CM, base frame, [m]."""
        return np.array(self.positions[WHEEL_NAMES.index(wheel)])

    @property
    def inertia_matrix(self) -> np.ndarray:
        """Inertia of one wheel about its centre (a solid cylinder, axle along y), [kg m^2]."""
        return np.array(_cylinder_inertia(self.mass, self.radius, self.width, (0.0, 1.0, 0.0)))


@dataclass(frozen=True)
class SuspensionParams:
    """Linear spring-damper between the base and each wheel, along the base z axis.

    The suspension coordinate ``s`` of a wheel is its travel along the base z
    axis from the position in :attr:`WheelParams.positions` (positive up, i.e.
    compression). The force pushing base and wheel apart is
    ``preload + stiffness * s + damping * sdot``.

    Attributes:
        stiffness: Spring rate k, in [N/m].
        damping: Viscous damping C, in [N s/m].
        preload: Force at ``s = 0``, in [N]. None (the default) sets, per wheel,
            the static corner load of the sprung mass at the home posture, so
            the robot rests with ``s = 0`` (its design height). ``0.0`` makes
            ``s = 0`` the spring's free length.
        stroke: Largest travel either way, ``|s| <= stroke``, in [m]; beyond it a
            bump stop acts. None (the default) derives it from the geometry: one
            wheel radius (see :meth:`RobotParams.suspension_stroke`).
        bump_stiffness: Spring rate of the bump stop beyond the stroke, in [N/m].
            None (the default) is 10 x ``stiffness``.
    """

    stiffness: float = 45e4
    damping: float = 15e3
    preload: float | None = None
    stroke: float | None = None
    bump_stiffness: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "stiffness", _positive("stiffness", self.stiffness, "[N/m]"))
        object.__setattr__(self, "damping", _non_negative("damping", self.damping, "[N s/m]"))
        if self.preload is not None:
            object.__setattr__(self, "preload", _finite("preload", self.preload, "[N]"))
        if self.stroke is not None:
            object.__setattr__(self, "stroke", _positive("stroke", self.stroke, "[m]"))
        if self.bump_stiffness is not None:
            object.__setattr__(self, "bump_stiffness", _positive("bump_stiffness", self.bump_stiffness, "[N/m]"))

    @property
    def bump_stop_stiffness(self) -> float:
        """Spring rate of the bump stops, [N/m]: ``bump_stiffness`` or 10 x ``stiffness``."""
        return self.bump_stiffness if self.bump_stiffness is not None else 10.0 * self.stiffness


@dataclass(frozen=True)
class TireParams:
    """The tire: radial spring-damper (unilateral: pushes only, never pulls) and, with
    ``RobotParams.traction = "tire"``, slip forces (:mod:`swmr.tire`).

    The slip fields are used only by the tire traction model: Pacejka's Magic Formula
    ``D sin(C atan(B x - E (B x - atan(B x))))`` with ``D = mu Fz`` (``mu`` from the terrain),
    per direction (``long_*`` in the slip ratio, ``lat_*`` in the slip angle [rad]), and
    first-order relaxation of the slips over a rolling distance.

    Attributes:
        stiffness: Radial stiffness kt, in [N/m].
        damping: Radial damping, in [N s/m]; the paper has none.
        long_B, long_C, long_E: Magic Formula stiffness, shape and curvature factors of the
            longitudinal force [-] (1 <= C < 2, E <= 1).
        lat_B, lat_C, lat_E: The same for the lateral force, slip angle in [rad]. The default
            E = -1 puts the peak side force at a slip angle of 0.186 rad (10.6 deg), 0.91 mu Fz
            when sliding sideways (a choice of ours, in the usual 5-15 deg range of peak side
            force; with the longitudinal E = 0.97 the lateral peak would lie beyond pi/2).
        relaxation_long, relaxation_lat: Relaxation lengths of the slip ratio and of the
            slip angle near zero slip, [m]: the rolling distance over which a small slip builds
            up (63 %); the default 0.5 m is the order of a large tire's radius, and keeps the
            wheel's spin on its slip (about 320 rad/s on the paper robot) within a 5 ms step.
        rolling_resistance: Rolling-resistance coefficient f_r [-]: a moment ``f_r Fz R_l`` about
            the axle against the spin (``R_l`` the loaded radius; smoothed through zero spin,
            :func:`swmr.tire.rolling_resistance_moment`; 0: none).
    """

    stiffness: float = 45e5
    damping: float = 0.0
    long_B: float = 10.0
    long_C: float = 1.9
    long_E: float = 0.97
    lat_B: float = 10.0
    lat_C: float = 1.3
    lat_E: float = -1.0
    relaxation_long: float = 0.5
    relaxation_lat: float = 0.5
    rolling_resistance: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "stiffness", _positive("stiffness", self.stiffness, "[N/m]"))
        object.__setattr__(self, "damping", _non_negative("damping", self.damping, "[N s/m]"))
        for axis in ("long", "lat"):
            b = _positive(f"{axis}_B", getattr(self, f"{axis}_B"), "[-]")
            c = _finite(f"{axis}_C", getattr(self, f"{axis}_C"), "[-]")
            if not 1.0 <= c < 2.0:
                # C >= 1: the curve reaches its peak D = mu Fz; C < 2: the force keeps the sign of the slip
                raise ParameterError(f"{axis}_C", c, "must be in [1, 2) (peak mu Fz reached; force never reverses)")
            e = _finite(f"{axis}_E", getattr(self, f"{axis}_E"), "[-]")
            if e > 1.0:
                raise ParameterError(f"{axis}_E", e, "must be <= 1 (the curve stays monotonic in its argument)")
            object.__setattr__(self, f"{axis}_B", b)
            object.__setattr__(self, f"{axis}_C", c)
            object.__setattr__(self, f"{axis}_E", e)
        for name in ("relaxation_long", "relaxation_lat"):
            object.__setattr__(self, name, _positive(name, getattr(self, name), "[m]"))
        object.__setattr__(
            self, "rolling_resistance", _non_negative("rolling_resistance", self.rolling_resistance, "[-]")
        )


def checked_joint_labels(labels: Any, n: int, name: str = "joint_labels") -> tuple[str, ...]:
    """``labels`` as a tuple of ``n`` distinct non-empty strings (one per joint of an arm), or a
    :class:`ParameterError` naming the entry at fault."""
    labels = _seq(name, labels, n)
    for i, label in enumerate(labels):
        if not isinstance(label, str) or not label.strip():
            raise ParameterError(f"{name}[{i}]", label, "must be a non-empty string")
    seen: dict[str, int] = {}
    for i, label in enumerate(labels):
        if label in seen:
            raise ParameterError(name, list(labels), f"must be distinct: entries {seen[label]} and {i} are {label!r}")
        seen[label] = i
    return tuple(labels)


def default_joint_labels(joint_types: Sequence[Any], joint_axes: Sequence[Vec3]) -> tuple[str, ...]:
    """The default roles of an arm's joints: ``("waist", "shoulder", "elbow")`` for a PUMA-like
    arm -- three revolute joints, the first about the mount's z axis, the other two parallel to
    each other and perpendicular to it (the paper's arms) -- and ``joint1`` .. ``jointP`` for any
    other arm.

    Args:
        joint_types: Each joint's :class:`JointType`.
        joint_axes: Each joint's unit axis in its parent link's frame (all parallel to the mount
            frame at zero joint values) [-].
    """
    n = len(joint_types)
    if n == 3 and all(JointType(t) is JointType.REVOLUTE for t in joint_types):
        a1, a2, a3 = (np.asarray(a, dtype=float) for a in joint_axes)
        tol = 1e-9  # unit axes: |cos| within 1e-9 of 1 (parallel) or of 0 (perpendicular)
        if (abs(abs(a1[2]) - 1.0) < tol and abs(abs(float(a2 @ a3)) - 1.0) < tol
                and abs(float(a1 @ a2)) < tol):
            return ("waist", "shoulder", "elbow")
    return tuple(f"joint{j + 1}" for j in range(n))


@dataclass(frozen=True)
class ArmParams:
    """A serial arm mounted on the base: P links, P joints (revolute or prismatic).

    All link frames are parallel to the mount frame at zero joint values. Joint
    ``j`` sits at the origin of link ``j``'s frame; the next joint is
    ``link_lengths[j] * link_directions[j]`` away from it (in link ``j``'s frame).
    A prismatic joint slides link ``j`` along its axis; the joint value 0 is
    the geometry above.

    Attributes:
        name: Unique arm name, used in joint names ``<name>_q<j>`` (j from 1).
        mount: Position of joint 1 relative to the base CM, base frame, [m].
        link_masses: Mass of each link, [kg].
        link_lengths: Distance from joint j to joint j+1 (or to the tip), [m].
        joint_types: :class:`JointType` of each joint; default all revolute.
        joint_axes: Axis of each joint in the frame of its parent link; default
            the PUMA pattern (z, then -y for the rest: positive lifts the arm).
        link_directions: Unit direction from joint j to joint j+1 in link j's
            frame; default z for link 1, x for the rest (a PUMA).
        link_radii: Radius of the solid cylinder each link is modelled as
            (default inertia and visual), [m]. None (the default): 5 % of each link's
            length, derived by :attr:`radii` (so a ``replace()`` of the lengths derives
            it afresh); the field keeps what was given.
        link_inertias: 3x3 inertia about each link's CM in its frame [kg m^2];
            None derives them from the cylinders.
        link_coms: CM of each link relative to its joint, link frame, [m]; None
            puts it at the middle of the link.
        home: Joint values of the home posture, [rad] or [m].
        joint_limits: ``(lower, upper)`` of each joint, [rad] or [m]. None (the
            default) takes two turns either way for a revolute joint
            (``+-4 pi``, as the URDF has always written them) and one link length
            either way for a prismatic joint (a slide no longer than its link).
        mount_rpy: Orientation of the mount frame relative to the base frame, in
            the URDF's convention: roll, pitch, yaw about the fixed x, y, z axes,
            i.e. ``R = Rz(yaw) Ry(pitch) Rx(roll)`` -- not the paper's
            ``Rx Ry Rz`` used for the base's roll/pitch/yaw columns, [rad].
        joint_labels: The role of each joint, shown in the figures' legends
            (``armR shoulder``); non-empty and distinct. None (the default) takes
            :func:`default_joint_labels`: ``waist, shoulder, elbow`` for a PUMA
            (the paper's arms), ``joint1`` .. ``jointP`` otherwise; the field stays
            None and :attr:`labels` gives the labels in force. Only a label: the
            columns stay ``<name>_q<j>``.
    """

    name: str
    mount: Vec3
    link_masses: tuple[float, ...]
    link_lengths: tuple[float, ...]
    joint_types: tuple[JointType, ...] | None = None
    joint_axes: tuple[Vec3, ...] | None = None
    link_directions: tuple[Vec3, ...] | None = None
    link_radii: tuple[float, ...] | None = None
    link_inertias: tuple[tuple[Vec3, Vec3, Vec3], ...] | None = None
    link_coms: tuple[Vec3, ...] | None = None
    home: tuple[float, ...] | None = None
    mount_rpy: Vec3 = (0.0, 0.0, 0.0)
    joint_limits: tuple[tuple[float, float], ...] | None = None
    joint_labels: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", self.name):
            raise ParameterError("name", self.name, "must be an identifier (letters, digits, _)")
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("mount", _vec("mount", self.mount, 3, "[m]"))
        set_("mount_rpy", _vec("mount_rpy", self.mount_rpy, 3, "[rad]"))
        masses = _seq("link_masses", self.link_masses, max_len=limits.MAX_ARM_JOINTS, why=_ARM_JOINTS_WHY)
        n = len(masses)
        if n == 0:
            raise ParameterError("link_masses", self.link_masses, "must have at least one link")
        set_("link_masses", tuple(_positive(f"link_masses[{i}]", m, "[kg]") for i, m in enumerate(masses)))
        lengths = _seq("link_lengths", self.link_lengths, n)
        set_("link_lengths", tuple(_positive(f"link_lengths[{i}]", x, "[m]") for i, x in enumerate(lengths)))

        types = self.joint_types if self.joint_types is not None else (JointType.REVOLUTE,) * n
        types = _seq("joint_types", types, n)
        parsed = []
        for i, t in enumerate(types):
            try:
                parsed.append(JointType(t) if not isinstance(t, JointType) else t)
            except ValueError:
                raise ParameterError(f"joint_types[{i}]", t, "must be 'revolute' or 'prismatic'") from None
        set_("joint_types", tuple(parsed))

        axes = self.joint_axes
        if axes is None:
            axes = ((0.0, 0.0, 1.0),) + ((0.0, -1.0, 0.0),) * (n - 1)
        axes = _seq("joint_axes", axes, n)
        set_("joint_axes", tuple(_unit_vec(f"joint_axes[{i}]", a) for i, a in enumerate(axes)))

        dirs = self.link_directions
        if dirs is None:
            dirs = ((0.0, 0.0, 1.0),) + ((1.0, 0.0, 0.0),) * (n - 1)
        dirs = _seq("link_directions", dirs, n)
        set_("link_directions", tuple(_unit_vec(f"link_directions[{i}]", d) for i, d in enumerate(dirs)))

        if self.link_radii is not None:  # None: derived by `radii` from the lengths
            radii = _seq("link_radii", self.link_radii, n)
            set_("link_radii", tuple(_positive(f"link_radii[{i}]", r, "[m]") for i, r in enumerate(radii)))

        if self.link_inertias is not None:
            inertias = _seq("link_inertias", self.link_inertias, n)
            set_("link_inertias", tuple(_inertia(f"link_inertias[{i}]", x) for i, x in enumerate(inertias)))
        if self.link_coms is not None:
            coms = _seq("link_coms", self.link_coms, n)
            set_("link_coms", tuple(_vec(f"link_coms[{i}]", c, 3, "[m]") for i, c in enumerate(coms)))

        home = self.home if self.home is not None else (0.0,) * n
        home = _seq("home", home, n)
        set_("home", tuple(_finite(f"home[{i}]", h, "[rad or m]") for i, h in enumerate(home)))

        if self.joint_limits is not None:
            rows = _seq("joint_limits", self.joint_limits, n)
            bounds = tuple(_vec(f"joint_limits[{i}]", r, 2, "[rad or m]") for i, r in enumerate(rows))
            for i, (lo, hi) in enumerate(bounds):
                if not lo < hi:
                    raise ParameterError(f"joint_limits[{i}]", (lo, hi), "must be (lower, upper) with lower < upper")
            set_("joint_limits", bounds)

        # the field keeps what was given (None: not set); the default is derived by `labels`, so
        # that a replace() of joint_types or of the number of links derives it afresh
        if self.joint_labels is not None:
            set_("joint_labels", checked_joint_labels(self.joint_labels, n))

    @property
    def radii(self) -> tuple[float, ...]:
        """The radius of each link's cylinder [m]: ``link_radii`` when given, else 5 % of its length."""
        if self.link_radii is not None:
            return self.link_radii
        return tuple(0.05 * x for x in self.link_lengths)

    @property
    def labels(self) -> tuple[str, ...]:
        """The role of each joint, in the figures' legends: ``joint_labels`` when given, else
        :func:`default_joint_labels` of the arm's joint types and axes."""
        if self.joint_labels is not None:
            return self.joint_labels
        return default_joint_labels(self.joint_types, self.joint_axes)

    @property
    def position_limits(self) -> tuple[tuple[float, float], ...]:
        """``(lower, upper)`` of each joint, [rad] or [m]: ``joint_limits`` or the defaults."""
        if self.joint_limits is not None:
            return self.joint_limits
        return tuple(
            (-self.link_lengths[j], self.link_lengths[j]) if t is JointType.PRISMATIC else (-4 * math.pi, 4 * math.pi)
            for j, t in enumerate(self.joint_types)
        )

    @property
    def n_joints(self) -> int:
        """Number of joints (= links) P."""
        return len(self.link_masses)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """``<name>_q1`` ... ``<name>_qP``."""
        return tuple(f"{self.name}_q{j + 1}" for j in range(self.n_joints))

    @property
    def total_mass(self) -> float:
        """Sum of the link masses, [kg]."""
        return float(sum(self.link_masses))

    def joint_offset(self, j: int) -> np.ndarray:
        """Vector from joint j to joint j+1 at zero joint value, link j frame, [m]."""
        return self.link_lengths[j] * np.asarray(self.link_directions[j])

    def link_com(self, j: int) -> np.ndarray:
        """CM of link j relative to joint j, link frame, [m]."""
        if self.link_coms is not None:
            return np.asarray(self.link_coms[j])
        return 0.5 * self.joint_offset(j)

    def link_inertia(self, j: int) -> np.ndarray:
        """Inertia of link j about its CM, link frame, ``(3, 3)`` in [kg m^2]."""
        if self.link_inertias is not None:
            return np.array(self.link_inertias[j])
        return np.array(
            _cylinder_inertia(
                self.link_masses[j], self.radii[j], self.link_lengths[j], self.link_directions[j]
            )
        )


TRACTION_MODELS = ("paper", "tire")
"""``RobotParams.traction``: ``"paper"`` (the paper's course keeper, no wheel spin) or ``"tire"``."""

STEERING_KINDS = ("ackermann", "skid")
"""``RobotParams.steering`` (tire traction only): steered front wheels, or skid steering."""


@dataclass(frozen=True)
class DriveParams:
    """Wheel motors and steering actuators, used with ``traction = "tire"``.

    Attributes:
        torque_limit: Largest drive or brake torque of one wheel motor, [N m]; None (the
            default) derives it: ``0.8 x`` the static load of a wheel ``x`` the wheel radius,
            enough to reach the friction limit on a road of mu = 0.8
            (see :meth:`RobotParams.wheel_torque_limit`).
        driven: Wheels with a motor (any of FR, FL, BR, BL); default all four.
        max_steer: Largest steering angle of a steered wheel, [rad].
        steer_frequency: Natural frequency of the steering servo, [rad/s]: the steer
            angle follows its command as a critically damped (``steer_damping``) 2nd-order loop.
        steer_damping: Damping ratio of the steering servo [-].
    """

    torque_limit: float | None = None
    driven: tuple[str, ...] = WHEEL_NAMES
    max_steer: float = 0.6
    steer_frequency: float = 20.0
    steer_damping: float = 1.0

    def __post_init__(self) -> None:
        if self.torque_limit is not None:
            object.__setattr__(self, "torque_limit", _positive("torque_limit", self.torque_limit, "[N m]"))
        driven = _seq("driven", self.driven)
        for i, w in enumerate(driven):
            if w not in WHEEL_NAMES:
                raise ParameterError(f"driven[{i}]", w, f"must be one of {list(WHEEL_NAMES)}")
        if len(set(driven)) != len(driven):
            raise ParameterError("driven", list(driven), "must not name a wheel twice")
        object.__setattr__(self, "driven", tuple(driven))
        max_steer = _positive("max_steer", self.max_steer, "[rad]")
        if max_steer >= math.pi / 2:
            raise ParameterError("max_steer", max_steer, "must be < pi/2 [rad]")
        object.__setattr__(self, "max_steer", max_steer)
        object.__setattr__(self, "steer_frequency", _positive("steer_frequency", self.steer_frequency, "[rad/s]"))
        object.__setattr__(self, "steer_damping", _positive("steer_damping", self.steer_damping, "[-]"))


def is_prismatic(joint_type: Any) -> bool:
    """Whether an arm joint's type is prismatic: a :class:`JointType` of swmr's own arms, or the
    URDF type string of an arm from a file (``"prismatic"``; else revolute or continuous)."""
    return joint_type is JointType.PRISMATIC or joint_type == "prismatic"


def _check_shared_links(base, arms) -> None:
    """Refuse two arms of a whole-robot URDF (the base's file) that own a link twice (an arm's subtree
    holding the other's root, or one root link for both): its mass would count twice. (Two arms from
    one arm's file are two copies of it: they share nothing.)"""
    if isinstance(base, BaseParams):
        return
    urdf_arms = [(i, a) for i, a in enumerate(arms) if not isinstance(a, ArmParams) and a.urdf == base.urdf]
    for k, (i, a) in enumerate(urdf_arms):
        for j, b in urdf_arms[k + 1:]:
            shared = sorted(set(a.subtree) & set(b.subtree))
            if shared:
                raise ParameterError(
                    f"arms[{j}].root", b.root,
                    f"gives arm {b.name!r} links that arm {a.name!r} (arms[{i}], root {a.root!r}) owns too, e.g. "
                    f"{shared[:4]}: each link counts once; arms hanging from one shared link are not supported",
                )


def _is_urdf_base(base: Any) -> bool:
    """Whether ``base`` is a :class:`swmr.urdf_base.BaseSpec` (imported only when needed)."""
    from swmr.urdf_base import BaseSpec

    return isinstance(base, BaseSpec)


def _is_urdf_arm(arm: Any) -> bool:
    """Whether ``arm`` is a :class:`swmr.urdf_arm.ArmSpec` (imported here only when needed: that
    module imports this one)."""
    from swmr.urdf_arm import ArmSpec

    return isinstance(arm, ArmSpec)


@dataclass(frozen=True)
class RobotParams:
    """A suspended wheeled mobile robot with arms.

    Attributes:
        name: Robot name (URDF robot name).
        base: The sprung base: :class:`BaseParams` (a box) or :class:`swmr.urdf_base.BaseSpec` (the
            rigid part of a whole-robot URDF).
        wheel: The four wheels (all alike).
        suspension: The four suspensions (all alike).
        tire: The four tires (all alike).
        arms: The arms, any number, unique names: :class:`ArmParams` (swmr's own serial arm) or
            :class:`swmr.urdf_arm.ArmSpec` (an arm from a URDF file).
        gravity: Magnitude of gravity, along -z of the world, [m/s^2].
        traction: How the ground drives the robot: ``"paper"`` (default; the paper's course
            keeper, wheels that do not spin, the model of the paper) or ``"tire"`` (wheels on
            spin joints, slip forces of :mod:`swmr.tire`, motors and a driver, :mod:`swmr.driver`).
        steering: With ``traction = "tire"``: ``"ackermann"`` (steer joints on the front wheels)
            or ``"skid"`` (no steer joints; turning by left/right wheel torques).
        drive: Wheel motors and steering actuators (tire traction only).
    """

    name: str = "swmr"
    base: BaseParams = field(default_factory=BaseParams)
    wheel: WheelParams = field(default_factory=WheelParams)
    suspension: SuspensionParams = field(default_factory=SuspensionParams)
    tire: TireParams = field(default_factory=TireParams)
    arms: tuple[ArmParams, ...] = ()
    gravity: float = 9.81
    traction: str = "paper"
    steering: str = "ackermann"
    drive: DriveParams = field(default_factory=DriveParams)

    def __post_init__(self) -> None:
        if not isinstance(self.base, BaseParams) and not _is_urdf_base(self.base):
            raise ParameterError("base", self.base, "must be a BaseParams or a BaseSpec (a base from a URDF)")
        for key, cls in (
            ("wheel", WheelParams),
            ("suspension", SuspensionParams),
            ("tire", TireParams),
            ("drive", DriveParams),
        ):
            if not isinstance(getattr(self, key), cls):
                raise ParameterError(key, getattr(self, key), f"must be a {cls.__name__}")
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError("name", self.name, "must be a non-empty string")
        arms = _seq("arms", self.arms, max_len=limits.MAX_ARM_JOINTS, why=_ARM_JOINTS_WHY)
        seen: dict[str, int] = {}
        for i, arm in enumerate(arms):
            if not isinstance(arm, ArmParams) and not _is_urdf_arm(arm):
                raise ParameterError(f"arms[{i}]", arm, "must be an ArmParams or an ArmSpec (an arm from a URDF)")
            if arm.name in seen:
                raise ParameterError(
                    f"arms[{i}].name", arm.name, f"duplicates the name of arms[{seen[arm.name]}]"
                )
            seen[arm.name] = i
        _check_shared_links(self.base, arms)
        joints = sum(arm.n_joints for arm in arms)
        if joints > limits.MAX_ARM_JOINTS:
            raise ParameterError(
                "arms", f"{joints} joints in {len(arms)} arms",
                f"is more than {limits.MAX_ARM_JOINTS} arm joints in all, i.e. nv = {10 + joints} > {limits.MAX_DOF} DOF "
                f"(swmr.limits.MAX_DOF: one pinocchio.Data takes {limits.PIN_DATA_BYTES_PER_NV3} nv^3 bytes, "
                f"{limits.PIN_DATA_BYTES_PER_NV3 * (10 + joints) ** 3 / 1e9:.3g} GB at nv = {10 + joints})",
            )
        object.__setattr__(self, "arms", arms)
        object.__setattr__(self, "gravity", _positive("gravity", self.gravity, "[m/s^2]"))
        if self.traction not in TRACTION_MODELS:
            raise ParameterError("traction", self.traction, f"must be one of {list(TRACTION_MODELS)}")
        if self.steering not in STEERING_KINDS:
            raise ParameterError("steering", self.steering, f"must be one of {list(STEERING_KINDS)}")

    @property
    def arm_names(self) -> tuple[str, ...]:
        """Names of the arms in order."""
        return tuple(a.name for a in self.arms)

    def arm(self, name: str) -> ArmParams:
        """The arm called ``name``."""
        for a in self.arms:
            if a.name == name:
                return a
        from swmr.errors import UnknownNameError

        raise UnknownNameError(f"no arm named {name!r}; arms are {list(self.arm_names)}")

    @property
    def total_mass(self) -> float:
        """Base + 4 wheels + all arm links, [kg]."""
        return self.base.mass + 4 * self.wheel.mass + sum(a.total_mass for a in self.arms)

    @property
    def sprung_mass(self) -> float:
        """Mass carried by the suspension: base + arms, [kg]."""
        return self.base.mass + sum(a.total_mass for a in self.arms)

    @property
    def steered_wheels(self) -> tuple[str, ...]:
        """Wheels on steer joints: FR and FL with tire traction and Ackermann steering, else none."""
        return ("FR", "FL") if self.traction == "tire" and self.steering == "ackermann" else ()

    @property
    def wheel_torque_limit(self) -> float:
        """Largest torque of one wheel motor, [N m]: ``drive.torque_limit`` or, by default,
        ``0.8 x total_mass x gravity / 4 x wheel.radius`` (the friction limit of a static
        wheel load on mu = 0.8)."""
        if self.drive.torque_limit is not None:
            return self.drive.torque_limit
        return 0.8 * self.total_mass * self.gravity / 4.0 * self.wheel.radius

    @property
    def suspension_stroke(self) -> float:
        """Largest suspension travel either way before the bump stop, [m].

        ``suspension.stroke``, or by default one wheel radius: an assumption (the
        paper gives no stroke) that keeps the paper's manoeuvre, whose travel stays
        within a few centimetres, clear of the stops.
        """
        s = self.suspension.stroke
        return s if s is not None else self.wheel.radius


# --- changing one nested field --------------------------------------------------------------------

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")


def _parse_path(path: str) -> list[str | int]:
    parts: list[str | int] = []
    for chunk in path.split("."):
        pos = 0
        while pos < len(chunk):
            m = _TOKEN.match(chunk, pos)
            if not m:
                raise ParameterError(path, path, "is not a parameter path like 'arms[1].link_masses[2]'")
            parts.append(m.group(1) if m.group(1) else int(m.group(2)))
            pos = m.end()
    return parts


def _set_in(obj: Any, parts: list[str | int], value: Any, done: str) -> Any:
    if not parts:
        return value
    head, rest = parts[0], parts[1:]
    here = f"{done}[{head}]" if isinstance(head, int) else (f"{done}.{head}" if done else head)
    if isinstance(head, int):
        if obj is None:
            raise ParameterError(here, value, f"is an entry of {done}, which is not set: give the whole list")
        items = list(obj)
        if not 0 <= head < len(items):
            raise ParameterError(here, value, f"index out of range (length {len(items)})")
        items[head] = _set_in(items[head], rest, value, here)
        return tuple(items)
    if not dataclasses.is_dataclass(obj) or head not in {f.name for f in dataclasses.fields(obj)}:
        raise ParameterError(here, value, "is not a parameter")
    child = _set_in(getattr(obj, head), rest, value, here)
    try:
        return dataclasses.replace(obj, **{head: child})
    except ParameterError as err:
        raise (err.with_prefix(done) if done else err) from None


def with_value(params: RobotParams, path: str, value: Any) -> RobotParams:
    """A copy of ``params`` with the field at ``path`` set to ``value``.

    Args:
        params: Parameters to start from.
        path: Dotted path, e.g. ``"suspension.stiffness"`` or ``"arms[1].link_masses[2]"``.
        value: The new value (SI units).

    Raises:
        ParameterError: If the path does not exist or the value is invalid; the
            message carries the full path.
    """
    return _set_in(params, _parse_path(path), value, "")


# --- the paper's benchmark ------------------------------------------------------------------------


def puma_arm(name: str, mount: Vec3, *, home: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> ArmParams:
    """The paper's 3-DOF PUMA-560-style arm (waist, shoulder, elbow; no wrist).

    Link 1 is vertical (waist about z); links 2 and 3 point forward (+x) at zero
    and turn about -y, so positive shoulder/elbow angles lift the arm.
    """
    return ArmParams(
        name=name,
        mount=mount,
        link_masses=(2_000.0, 1_830.0, 688.0),  # paper, section 3.2
        link_lengths=(1.0, 5.2, 1.8),  # paper, section 3.2
        link_radii=(0.30, 0.20, 0.12),  # assumption: solid cylinders of these radii
        home=home,  # assumption: stretched forward, horizontal
    )


def _paper_params() -> RobotParams:
    # assumption: arms on the top face of the base, towards the rear, mirrored about x.
    arms = (puma_arm("armR", (-1.5, -0.9, 0.5)), puma_arm("armL", (-1.5, 0.9, 0.5)))
    base = BaseParams(mass=18_000.0, size=(6.0, 3.0, 1.0))  # mass: paper; size: assumption
    # assumption: wheels centred (in x) under the sprung CM at the home posture, so that the four
    # static corner loads are equal; wheelbase 4 m, track 3.4 m, centres 0.8 m below the base CM.
    x_cm = sum(a.total_mass * _arm_com_x(a) for a in arms) / (base.mass + sum(a.total_mass for a in arms))
    half_wb, half_track, z_w = 2.0, 1.7, -0.8
    wheel = WheelParams(
        mass=100.0,  # paper
        radius=0.5,  # assumption
        width=0.4,  # assumption
        positions=(
            (x_cm + half_wb, -half_track, z_w),
            (x_cm + half_wb, half_track, z_w),
            (x_cm - half_wb, -half_track, z_w),
            (x_cm - half_wb, half_track, z_w),
        ),
    )
    return RobotParams(
        name="swmr_paper",
        base=base,
        wheel=wheel,
        suspension=SuspensionParams(stiffness=45e4, damping=15e3),  # paper; preload: design height
        tire=TireParams(stiffness=45e5, damping=0.0),  # paper (no tire damping given)
        arms=arms,
        gravity=9.81,  # assumption (the paper gives none)
    )


def _arm_com_x(arm: ArmParams) -> float:
    """x of the arm's CM in the base frame at its home posture (PUMA geometry, mount not rotated)."""
    # Only used to balance PAPER's wheels; the model computes the general case with Pinocchio.
    q1, q2, q3 = arm.home
    l2, l3 = arm.link_lengths[1], arm.link_lengths[2]
    moment = arm.link_masses[1] * 0.5 * l2 * math.cos(q2)  # link 1 is vertical: no x lever
    moment += arm.link_masses[2] * (l2 * math.cos(q2) + 0.5 * l3 * math.cos(q2 + q3))
    reach = moment / arm.total_mass * math.cos(q1)
    return arm.mount[0] + reach


PAPER: RobotParams = _paper_params()
"""The paper's spatial benchmark (EQUATIONS.md section 1), assumptions marked in the source."""
