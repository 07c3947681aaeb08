"""Arms from URDF files: a serial chain root -> tip cut out of a URDF, checked, ready to mount.

An :class:`ArmSpec` names a URDF file, the link mounted on the base (``root``) and the
end-effector link (``tip``). The arm is the subtree below ``root``, as Pinocchio loads it:

- the chain root -> tip must be serial (one path); its movable joints (revolute, continuous,
  prismatic) are the arm's joints, proximal first; its fixed joints stay fixed (Pinocchio
  merges them into the links);
- every other movable joint of the subtree (a gripper beyond the tip, a side branch off the
  chain) is locked at a value the user gives (default 0) and becomes fixed; its links keep
  their mass, and :attr:`ArmSpec.notes` says so.

Every link and joint of the arm is renamed ``<name>_<original>``, so that arms from the same
file (a left and a right UR5) do not clash. :meth:`ArmSpec.urdf_parts` gives the links and
joints as yourdfpy objects, with a fixed joint ``<name>_mount_fixed`` from the base, for
:mod:`swmr.model` to splice into the robot's URDF.

The file is read safely: lxml with entities never resolved, no DTD loaded, no network; a
document with a DOCTYPE (the only way to declare entities or external references) is refused.
Mesh filenames (``package://``, relative, ``file://``) are resolved to absolute paths through
example-robot-data's share folder, ``ROS_PACKAGE_PATH`` and the URDF's folder.

Frames: the root link's frame is placed in the base frame at ``mount`` [m] and ``mount_rpy``
[rad] (URDF convention ``R = Rz(yaw) Ry(pitch) Rx(roll)``).
"""

from __future__ import annotations

import copy
import io
import math
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import yourdfpy
from lxml import etree

from swmr import limits
from swmr.errors import InputFileError, ParameterError, UnknownNameError
from swmr.params import checked_joint_labels

MAX_URDF_BYTES = 50_000_000  # [bytes] a URDF text; the largest in example-robot-data has ~0.5 MB
UNBOUNDED = 1e6  # [rad] or [m] position limit written for a continuous joint (one q entry in Pinocchio)
MOVABLE = ("revolute", "continuous", "prismatic")
_EXAMPLE_ROBOT_DATA = "example-robot-data"
_DOCTYPE = (
    "has a DOCTYPE (a DTD, where XML entities and external references are declared); swmr never "
    "expands entities nor fetches references: remove the DOCTYPE"
)


# --- reading the file ---------------------------------------------------------------------------


def _safe_parser() -> etree.XMLParser:
    return etree.XMLParser(
        resolve_entities=False, no_network=True, load_dtd=False, dtd_validation=False, huge_tree=False,
        remove_blank_text=True,
    )


def read_urdf(path: str | os.PathLike) -> yourdfpy.Robot:
    """The robot of a URDF file, read safely (no entity expanded, nothing fetched).

    Raises:
        InputFileError: ``<path>: <reason>``: not a regular UTF-8 XML file within
            :data:`MAX_URDF_BYTES`, has a DOCTYPE or entity references, root element not ``robot``.
        FileNotFoundError: ``path`` does not exist.
    """
    path = os.path.abspath(os.fspath(path))
    st = os.stat(path)
    return copy.deepcopy(_read_urdf_cached(path, st.st_mtime_ns, st.st_size))


@lru_cache(maxsize=32)
def _read_urdf_cached(path: str, _mtime_ns: int, _size: int) -> yourdfpy.Robot:
    raw = limits.read_bounded(path, MAX_URDF_BYTES, "a URDF file", "swmr.urdf_arm.MAX_URDF_BYTES")
    try:
        tree = etree.parse(io.BytesIO(raw), _safe_parser())
    except etree.XMLSyntaxError as err:
        if b"<!DOCTYPE" in raw:
            raise InputFileError(path, f"{_DOCTYPE} (the parser says: {err})") from err
        raise InputFileError(path, f"is not well-formed XML ({err})") from err
    info = tree.docinfo
    if info.doctype or info.internalDTD is not None or info.system_url or info.public_id:
        raise InputFileError(path, _DOCTYPE)
    root = tree.getroot()
    if any(True for _ in root.iter(etree.Entity)):
        raise InputFileError(path, "has XML entity references; swmr never expands entities")
    if root.tag != "robot":
        raise InputFileError(path, f"root element is <{root.tag}>, not <robot> (not a URDF)")
    text = etree.tostring(root)  # the element only: no DOCTYPE, no entity left
    try:
        urdf = yourdfpy.URDF.load(io.BytesIO(text), load_meshes=False, build_scene_graph=False,
                                  build_collision_scene_graph=False, load_collision_meshes=False)
    except Exception as err:  # yourdfpy raises bare ValueError/TypeError/AttributeError on bad elements
        raise InputFileError(path, f"is not a valid URDF ({type(err).__name__}: {err})") from err
    return urdf.robot


# --- mesh filenames -----------------------------------------------------------------------------


def example_robot_data_robots() -> Path | None:
    """example-robot-data's ``robots`` share folder (it holds ``<pkg>_description`` folders), or None."""
    import importlib.metadata

    try:
        dist = importlib.metadata.distribution(_EXAMPLE_ROBOT_DATA)
    except importlib.metadata.PackageNotFoundError:
        return None
    folder = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    return folder if folder.is_dir() else None


def _package_candidates(pkg: str, rest: str, urdf_dir: Path | None) -> Iterable[Path]:
    """Where ``package://<pkg>/<rest>`` may be: the user's ROS_PACKAGE_PATH first (their own copy of
    a package wins), then example-robot-data's robots, then beside the URDF (``urdf_dir``; None: not)."""
    for folder in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
        if folder:
            yield Path(folder) / pkg / rest
            if Path(folder).name == pkg:
                yield Path(folder) / rest
    robots = example_robot_data_robots()
    if robots is not None:
        yield robots / pkg / rest
        yield robots.parent.parent / pkg / rest  # share/<pkg>: package://example-robot-data/robots/...
    if urdf_dir is None:
        return
    for ancestor in (urdf_dir, *urdf_dir.parents):
        if ancestor.name == pkg:
            yield ancestor / rest
    yield urdf_dir / pkg / rest
    yield urdf_dir / rest


def resolve_mesh_filename(filename: str, urdf_dir: str | os.PathLike) -> str | None:
    """Absolute path of a mesh file named in a URDF, or None if no candidate is a file.

    ``package://<pkg>/<rest>``: through each folder of ``ROS_PACKAGE_PATH`` (``<folder>/<pkg>/<rest>``,
    or ``<folder>/<rest>`` for a folder named ``<pkg>``), then example-robot-data's share folder,
    then beside the URDF (a folder ``<pkg>`` above it, ``<pkg>/<rest>`` or ``<rest>``
    in its folder). ``file://<path>`` and absolute paths as they are; relative paths relative to
    ``urdf_dir``. Other URLs (``http://``) are never fetched: None.
    """
    urdf_dir = Path(urdf_dir)
    if filename.startswith("package://"):
        pkg, _, rest = filename[len("package://"):].partition("/")
        candidates = _package_candidates(pkg, rest, urdf_dir) if pkg and rest else ()
    elif filename.startswith("file://"):
        candidates = (Path(filename[len("file://"):]),)
    elif re.match(r"^[A-Za-z][A-Za-z0-9+.-]*://", filename):
        candidates = ()
    else:
        candidates = (urdf_dir / filename,)
    for candidate in candidates:
        if candidate.is_file():
            return str(candidate.resolve())
    return None


def _urdf_path(path) -> str:
    """Absolute path of a URDF given as a path (relative to the current directory) or as
    ``package://<pkg>/<file>`` (found like a mesh, :func:`resolve_mesh_filename`)."""
    path = os.fspath(path)
    if isinstance(path, str) and path.startswith("package://"):  # e.g. one of example-robot-data's
        pkg, _, rest = path[len("package://"):].partition("/")
        found = next((str(c.resolve()) for c in (_package_candidates(pkg, rest, None) if pkg and rest else ())
                      if c.is_file()), None)  # never a same-named file of the current directory
        if found is None:
            raise ParameterError("urdf", path, "must name a file of a package (searched example-robot-data's "
                                               "robots and ROS_PACKAGE_PATH)")
        return found
    return os.path.abspath(path)


# --- the arm ------------------------------------------------------------------------------------


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` [rad] about the unit vector ``axis`` (Rodrigues)."""
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def _rpy_matrix(rpy) -> np.ndarray:
    r, p, y = rpy
    Rx = _rotation(np.array([1.0, 0.0, 0.0]), r)
    Ry = _rotation(np.array([0.0, 1.0, 0.0]), p)
    Rz = _rotation(np.array([0.0, 0.0, 1.0]), y)
    return Rz @ Ry @ Rx


def _joint_motion(joint: yourdfpy.Joint, value: float) -> np.ndarray:
    """4x4 motion of a 1-DOF joint at ``value`` [rad] or [m], in its own frame (its axis checked:
    :func:`checked_axis`)."""
    axis = checked_axis("", joint)
    T = np.eye(4)
    if joint.type == "prismatic":
        T[:3, 3] = value * axis
    else:
        T[:3, :3] = _rotation(axis, value)
    return T


def checked_sha256(path: str, expected: str | None) -> str:
    """The SHA-256 of the file ``path`` (hex); refused when ``expected`` is given and differs: the
    file changed since a result recorded it (its robot would not be the one simulated)."""
    import hashlib

    raw = limits.read_bounded(Path(path), MAX_URDF_BYTES, "a URDF file", "swmr.urdf_arm.MAX_URDF_BYTES")
    digest = hashlib.sha256(raw).hexdigest()
    if expected is not None and expected != digest:
        raise InputFileError(path, f"has changed since it was recorded (SHA-256 {digest[:16]}..., recorded "
                                   f"{str(expected)[:16]}...): the robot read from it would not be the one simulated")
    return digest


def checked_axis(path: str, joint: yourdfpy.Joint) -> np.ndarray:
    """The unit axis of a movable joint (URDF default x); a zero or non-finite axis is refused,
    naming the file and the joint (it would make the mass matrix singular)."""
    axis = np.array([1.0, 0.0, 0.0]) if joint.axis is None else np.asarray(joint.axis, dtype=float)
    norm = float(np.linalg.norm(axis)) if np.all(np.isfinite(axis)) else math.nan
    if not norm > 1e-9:
        raise InputFileError(path or "URDF", f"joint {joint.name!r}: axis {axis.tolist()} must be a non-zero direction")
    return axis / norm


def _vec3(field_name: str, value, unit: str) -> tuple[float, float, float]:
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError) as err:
        raise ParameterError(field_name, value, f"must be 3 numbers {unit}") from err
    if len(out) != 3 or not all(math.isfinite(v) for v in out):
        raise ParameterError(field_name, value, f"must be 3 finite numbers {unit}")
    return out


def _finite(field_name: str, value) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError) as err:
        raise ParameterError(field_name, value, "must be a number") from err
    if not math.isfinite(out):
        raise ParameterError(field_name, value, "must be finite")
    return out


def _identifier(text: str) -> str:
    """``text`` turned into an identifier (letters, digits, _), starting with a letter."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", text)
    return name if re.match(r"[A-Za-z]", name) else f"arm_{name}"


@dataclass(frozen=True)
class ArmSpec:
    """A serial arm cut out of a URDF file: the subtree below ``root``, mounted on the base.

    Attributes:
        name: Arm name, unique in the robot; prefix of every link and joint: ``<name>_<original>``.
        urdf: Absolute path of the URDF file (a relative one is made absolute against the cwd).
        root: Original name of the root link (mounted on the base).
        tip: Original name of the tip link (end effector).
        mount: Root link origin in the base frame, [m].
        mount_rpy: Root link orientation in the base frame, URDF convention
            ``R = Rz(yaw) Ry(pitch) Rx(roll)``, [rad].
        home: Joint values of the chain root -> tip, proximal first, [rad] or [m]; None: zeros
            (a joint whose limits exclude 0: its nearest limit, with a note).
        locked: ``(original joint name, value)`` for movable joints NOT on the chain (beyond the
            tip, or on side branches), [rad] or [m]; those not given are locked at 0.
        sha256: The file's SHA-256 (derived when None; when given, the file must still have it:
            a result's ``robot.json`` records it, so that a changed file is refused on load).
        joint_labels: The role of each chain joint, proximal first, shown in the figures'
            legends; non-empty and distinct. None (the default): the file's joint names, derived
            by :attr:`labels` (the field stays None).

    Derived on construction:
        n_joints: Number of movable joints on the chain.
        joint_names: Their prefixed names, proximal first.
        joint_types: Their URDF types (``revolute``, ``continuous``, ``prismatic``).
        total_mass: Mass of every link of the subtree below and including root, [kg].
        position_limits: ``(lower, upper)`` per chain joint, [rad] or [m]; continuous (and a
            missing bound): ``+-UNBOUNDED``.
        velocity_limits: Per chain joint, [rad/s] or [m/s]; inf where the file gives none.
        effort_limits: Per chain joint, [N m] or [N]; inf where the file gives none.
        mount_link: ``<name>_<root>``; tip_link: ``<name>_<tip>``.
        notes: What was done that the user should know (locked joints, massless links...).
    """

    name: str
    urdf: str
    root: str
    tip: str
    mount: tuple[float, float, float]
    mount_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    home: tuple[float, ...] | None = None
    locked: tuple[tuple[str, float], ...] = ()
    sha256: str | None = None
    joint_labels: tuple[str, ...] | None = None

    n_joints: int = field(init=False, compare=False, repr=False)
    joint_names: tuple[str, ...] = field(init=False, compare=False, repr=False)
    joint_types: tuple[str, ...] = field(init=False, compare=False, repr=False)
    total_mass: float = field(init=False, compare=False, repr=False)
    position_limits: tuple[tuple[float, float], ...] = field(init=False, compare=False, repr=False)
    velocity_limits: tuple[float, ...] = field(init=False, compare=False, repr=False)
    effort_limits: tuple[float, ...] = field(init=False, compare=False, repr=False)
    mount_link: str = field(init=False, compare=False, repr=False)
    tip_link: str = field(init=False, compare=False, repr=False)
    notes: tuple[str, ...] = field(init=False, compare=False, repr=False)
    _links: tuple = field(init=False, compare=False, repr=False)
    _joints: tuple = field(init=False, compare=False, repr=False)
    subtree: tuple = field(init=False, compare=False, repr=False)

    @classmethod
    def from_urdf(
        cls, path, *, root: str, tip: str, mount, mount_rpy=(0.0, 0.0, 0.0), name: str | None = None,
        home=None, locked: Mapping[str, float] | Iterable[tuple[str, float]] | None = None,
    ) -> ArmSpec:
        """The arm of the URDF file ``path`` from link ``root`` to link ``tip``.

        Args:
            path: URDF file; relative to the current directory, or ``package://<pkg>/<file>`` (found
                like a mesh: example-robot-data's robots, then ``ROS_PACKAGE_PATH``).
            root, tip, mount, mount_rpy, home: As the attributes.
            name: Arm name; None: the file's robot name made an identifier.
            locked: ``{joint: value}`` or pairs, for movable joints off the chain.
        """
        path = _urdf_path(path)
        if name is None:
            name = _identifier(read_urdf(path).name or Path(path).stem)
        if isinstance(locked, Mapping):
            locked = tuple(locked.items())
        return cls(
            name=name, urdf=path, root=root, tip=tip, mount=mount, mount_rpy=mount_rpy, home=home,
            locked=tuple(locked or ()),
        )

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)
        if not isinstance(self.name, str) or not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", self.name):
            raise ParameterError("name", self.name, "must be an identifier (letters, digits, _)")
        if len(self.name) > limits.MAX_NAME_LENGTH:
            raise ParameterError("name", self.name, f"must have at most {limits.MAX_NAME_LENGTH} characters")
        set_("urdf", _urdf_path(self.urdf))
        set_("mount", _vec3("mount", self.mount, "[m]"))
        set_("mount_rpy", _vec3("mount_rpy", self.mount_rpy, "[rad]"))
        try:
            locked = tuple((str(k), _finite(f"locked[{k!r}]", v)) for k, v in self.locked)
        except (TypeError, ValueError) as err:
            if isinstance(err, ParameterError):
                raise
            raise ParameterError("locked", self.locked, "must be pairs (joint name, value)") from err
        set_("locked", locked)
        set_("sha256", checked_sha256(self.urdf, self.sha256))
        _build(self, read_urdf(self.urdf))
        # the field keeps what was given (None: not set), the default is derived by `labels`: a
        # replace() of tip or urdf takes the new chain's joint names
        if self.joint_labels is not None:
            set_("joint_labels", checked_joint_labels(self.joint_labels, self.n_joints))

    @property
    def labels(self) -> tuple[str, ...]:
        """The role of each chain joint, proximal first, in the figures' legends: ``joint_labels``
        when given, else the file's joint names (``joint_names`` without the ``<name>_`` prefix)."""
        if self.joint_labels is not None:
            return self.joint_labels
        prefix = len(self.name) + 1  # joint_names are <name>_<the file's name>
        return tuple(j[prefix:] for j in self.joint_names)

    def urdf_parts(self, parent: str = "base") -> tuple[list[yourdfpy.Link], list[yourdfpy.Joint]]:
        """The arm's links and joints (prefixed, fresh copies), with its mount joint from ``parent``.

        Chain joints keep their type, axis, origin and limits; a continuous one becomes revolute
        with limits ``+-UNBOUNDED`` (one ``q`` entry in Pinocchio). Locked joints are fixed, their
        origin composed with their motion at the locked value. Visual meshes are kept with
        absolute filenames; collision geometry is dropped; inertials as the file gives them.
        """
        mount = np.eye(4)
        mount[:3, :3] = _rpy_matrix(self.mount_rpy)
        mount[:3, 3] = self.mount
        joint = yourdfpy.Joint(
            name=f"{self.name}_mount_fixed", type="fixed", parent=parent, child=self.mount_link, origin=mount,
        )
        return list(copy.deepcopy(self._links)), [joint, *copy.deepcopy(self._joints)]


def _build(spec: ArmSpec, robot: yourdfpy.Robot) -> None:
    """Check the file's subtree below ``spec.root`` and set ``spec``'s derived attributes."""
    set_ = lambda k, v: object.__setattr__(spec, k, v)
    path = spec.urdf
    links = {link.name: link for link in robot.links}
    names = sorted(links)
    for which, link_name in (("root", spec.root), ("tip", spec.tip)):
        if link_name not in links:
            raise UnknownNameError(f"{path}: {which} link {link_name!r} is not in the file; its links are {names}")
    parents: dict[str, list[yourdfpy.Joint]] = {}
    children: dict[str, list[yourdfpy.Joint]] = {}
    for joint in robot.joints:
        for end in (joint.parent, joint.child):
            if end not in links:
                raise InputFileError(path, f"joint {joint.name!r} names link {end!r}, which the file does not have")
        parents.setdefault(joint.child, []).append(joint)
        children.setdefault(joint.parent, []).append(joint)

    # the subtree below root, breadth first; a link reached twice is a loop (not a tree)
    subtree, sub_joints, frontier = [spec.root], [], [spec.root]
    while frontier:
        nxt = []
        for link_name in frontier:
            for joint in children.get(link_name, []):
                if joint.child in subtree or len(parents[joint.child]) > 1:
                    raise InputFileError(
                        path, f"link {joint.child!r} is the child of joints "
                        f"{[j.name for j in parents[joint.child]]}: two paths reach it, not a serial chain",
                    )
                subtree.append(joint.child)
                sub_joints.append(joint)
                nxt.append(joint.child)
        frontier = nxt
    if spec.tip not in subtree:
        raise InputFileError(
            path, f"tip link {spec.tip!r} is not below root link {spec.root!r}; the links below it are {subtree}",
        )

    # the chain: up from the tip
    chain: list[yourdfpy.Joint] = []
    link_name = spec.tip
    while link_name != spec.root:
        (joint,) = parents[link_name]
        chain.append(joint)
        link_name = joint.parent
    chain.reverse()
    chain_names = {j.name for j in chain}
    for joint in sub_joints:
        if joint.type not in (*MOVABLE, "fixed"):
            raise InputFileError(
                path, f"joint {joint.name!r} is {joint.type!r}; an arm has revolute, continuous, prismatic "
                "and fixed joints only",
            )
    movable = [j for j in chain if j.type in MOVABLE]
    if not movable:
        raise InputFileError(path, f"the chain from root link {spec.root!r} to tip link {spec.tip!r} has no movable "
                                   "joint: an arm needs at least one")
    for joint in movable:
        checked_axis(path, joint)

    # the movable joints off the chain: locked
    off_chain = {j.name: j for j in sub_joints if j.type in MOVABLE and j.name not in chain_names}
    given = dict(spec.locked)
    for joint_name in given:
        if joint_name not in off_chain:
            where = "is on the chain root->tip (it is an arm joint)" if joint_name in chain_names else "is not one"
            raise UnknownNameError(
                f"{path}: locked joint {joint_name!r} {where}; the movable joints off the chain are "
                f"{sorted(off_chain)}",
            )
    notes = []
    values = {}
    for joint_name, joint in off_chain.items():
        checked_axis(path, joint)
        if joint_name in given:
            values[joint_name] = given[joint_name]
        elif joint.mimic is not None and joint.mimic.joint in off_chain:
            mimicked = given.get(joint.mimic.joint, 0.0)
            multiplier = 1.0 if joint.mimic.multiplier is None else joint.mimic.multiplier
            offset = 0.0 if joint.mimic.offset is None else joint.mimic.offset
            values[joint_name] = multiplier * mimicked + offset
        else:
            values[joint_name] = 0.0
        lo, hi = _position_limits(joint)
        value = values[joint_name]
        unit = "m" if joint.type == "prismatic" else "rad"
        if not lo - 1e-12 <= value <= hi + 1e-12:
            raise ParameterError(f"locked[{joint_name!r}]", value, f"must be within [{lo:g}, {hi:g}] [{unit}]")
        beyond = _is_below(joint.parent, spec.tip, parents, spec.root)
        where = "beyond the tip" if beyond else f"off the chain (a side branch at link {joint.parent!r})"
        notes.append(f"joint {joint_name} {where} is locked at {value:g} {unit}")

    # links: inertials checked, visual meshes resolved, collisions dropped
    urdf_dir = Path(path).parent
    materials = {m.name: m for m in robot.materials or []}
    total_mass = 0.0
    new_links = []
    for link_name in subtree:
        link = copy.deepcopy(links[link_name])
        total_mass += _checked_mass(path, link)
        visuals = []
        for visual in link.visuals:
            geometry = visual.geometry
            if geometry is not None and geometry.mesh is not None:
                resolved = resolve_mesh_filename(geometry.mesh.filename, urdf_dir)
                if resolved is None:
                    raise InputFileError(
                        path, f"link {link_name!r}: mesh {geometry.mesh.filename!r} not found (looked in "
                        "example-robot-data, ROS_PACKAGE_PATH and beside the URDF)",
                    )
                geometry.mesh.filename = resolved
            visual.material = _material(spec.name, visual.material, materials, urdf_dir)
            visuals.append(visual)
        new_links.append(yourdfpy.Link(
            name=f"{spec.name}_{link_name}", inertial=link.inertial, visuals=visuals, collisions=[],
        ))
    if total_mass <= 0.0:
        raise InputFileError(path, f"the links below {spec.root!r} have no mass: an arm needs some")
    massless = [n for n in subtree if links[n].inertial is None]
    if massless:
        notes.append(f"links {massless} have no <inertial>: massless")

    # joints: prefixed; chain joints kept, continuous as revolute; locked ones fixed
    new_joints = []
    for joint in sub_joints:
        new = copy.deepcopy(joint)
        new.name = f"{spec.name}_{joint.name}"
        new.parent = f"{spec.name}_{joint.parent}"
        new.child = f"{spec.name}_{joint.child}"
        new.origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)
        new.mimic = None
        new.calibration = None
        new.safety_controller = None
        if joint.name in off_chain:
            new.origin = new.origin @ _joint_motion(joint, values[joint.name])
            new.type, new.axis, new.limit, new.dynamics = "fixed", None, None, None
        elif joint.type in MOVABLE:
            lo, hi = _position_limits(joint)
            effort, velocity = _rate_limits(joint)
            big = lambda x: x if math.isfinite(x) else UNBOUNDED
            new.type = "prismatic" if joint.type == "prismatic" else "revolute"
            new.limit = yourdfpy.Limit(effort=big(effort), velocity=big(velocity), lower=lo, upper=hi)
            if new.axis is None:
                new.axis = np.array([1.0, 0.0, 0.0])
            if joint.mimic is not None:
                notes.append(f"joint {joint.name} on the chain mimics {joint.mimic.joint} in the file; "
                             "it is an independent joint of the arm")
        new_joints.append(new)

    position_limits = tuple(_position_limits(j) for j in movable)
    rates = [_rate_limits(j) for j in movable]
    set_("subtree", tuple(subtree))
    set_("n_joints", len(movable))
    set_("joint_names", tuple(f"{spec.name}_{j.name}" for j in movable))
    set_("joint_types", tuple(j.type for j in movable))
    set_("total_mass", total_mass)
    set_("position_limits", position_limits)
    set_("velocity_limits", tuple(r[1] for r in rates))
    set_("effort_limits", tuple(r[0] for r in rates))
    set_("mount_link", f"{spec.name}_{spec.root}")
    set_("tip_link", f"{spec.name}_{spec.tip}")
    set_("_links", tuple(new_links))
    set_("_joints", tuple(new_joints))

    if spec.home is not None:
        try:
            home = tuple(_finite(f"home[{i}]", v) for i, v in enumerate(spec.home))
        except TypeError as err:
            raise ParameterError("home", spec.home, f"must be {len(movable)} numbers") from err
        if len(home) != len(movable):
            raise ParameterError(
                "home", spec.home, f"must have {len(movable)} values, one per joint {list(spec.joint_names)}",
            )
        for i, (value, (lo, hi), joint) in enumerate(zip(home, position_limits, movable)):
            if not lo - 1e-12 <= value <= hi + 1e-12:
                unit = "m" if joint.type == "prismatic" else "rad"
                raise ParameterError(f"home[{i}]", value, f"must be within [{lo:g}, {hi:g}] [{unit}] (joint {joint.name})")
        set_("home", home)
    else:  # zeros, moved into the joint limits where 0 is outside them (the Panda's elbow)
        home = tuple(min(max(0.0, lo), hi) for lo, hi in position_limits)
        for value, joint in zip(home, movable):
            if value != 0.0:
                notes.append(f"joint {joint.name}: home {value:g} (0 is outside its limits)")
        set_("home", home)
    set_("notes", tuple(notes))


def _is_below(link_name: str, ancestor: str, parents, stop: str) -> bool:
    """Whether ``link_name`` is ``ancestor`` or below it (searching up to ``stop``)."""
    while True:
        if link_name == ancestor:
            return True
        if link_name == stop:
            return False
        link_name = parents[link_name][0].parent


def _position_limits(joint: yourdfpy.Joint) -> tuple[float, float]:
    lim = joint.limit
    if joint.type == "continuous" or lim is None:
        return (-UNBOUNDED, UNBOUNDED)
    lo = -UNBOUNDED if lim.lower is None else float(lim.lower)
    hi = UNBOUNDED if lim.upper is None else float(lim.upper)
    return (lo, hi)


def _rate_limits(joint: yourdfpy.Joint) -> tuple[float, float]:
    """``(effort, velocity)`` limits of a joint; inf where the file gives none (or 0: CAD exporters'
    way of giving none)."""
    lim = joint.limit
    effort = math.inf if lim is None or lim.effort is None else float(lim.effort)
    velocity = math.inf if lim is None or lim.velocity is None else float(lim.velocity)
    # CAD exporters write effort="0" velocity="0" for "not given": no limit, not a locked joint
    return (effort if effort > 0.0 else math.inf), (velocity if velocity > 0.0 else math.inf)


def _checked_mass(path: str, link: yourdfpy.Link) -> float:
    """The mass of ``link`` [kg], refused unless > 0 with a positive (semi-)definite inertia.

    An inertial of mass 0 and inertia 0 (a frame such as UR's ``tool0``) is massless; a mass with
    inertia 0 is a point mass.
    """
    inertial = link.inertial
    if inertial is None:
        return 0.0
    mass = float(inertial.mass if inertial.mass is not None else 0.0)
    inertia = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(inertial.inertia, dtype=float)
    if not math.isfinite(mass) or not np.all(np.isfinite(inertia)):
        raise InputFileError(path, f"link {link.name!r}: inertial has a non-finite mass or inertia")
    if mass == 0.0 and not np.any(inertia):
        return 0.0
    if mass <= 0.0:
        raise InputFileError(path, f"link {link.name!r}: mass {mass:g} kg must be > 0")
    eig = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    # a point mass (inertia 0, e.g. Tiago's arm_tool_link) is physical; a negative principal moment
    # beyond round-off is not
    if eig.min() < -1e-9 * max(float(eig.max()), 1e-12):
        raise InputFileError(
            path, f"link {link.name!r}: inertia is not positive definite (eigenvalues {np.round(eig, 12).tolist()} kg m^2)",
        )
    # a rigid body's principal moments obey the triangle inequality (each <= the sum of the others)
    if eig.max() > (eig.sum() - eig.max()) * (1.0 + 1e-9) + 1e-12:
        raise InputFileError(
            path, f"link {link.name!r}: principal moments {np.round(eig, 12).tolist()} kg m^2 break the triangle "
            "inequality (the largest exceeds the sum of the other two): no rigid body has them",
        )
    return mass


def _material(prefix: str, material, materials, urdf_dir: Path):
    """A visual's material, self-contained (a reference to a robot-level material filled in)."""
    if material is None:
        return None
    material = copy.deepcopy(material)
    if material.color is None and material.texture is None and material.name in materials:
        material.color = copy.deepcopy(materials[material.name].color)
        material.texture = copy.deepcopy(materials[material.name].texture)
    if material.texture is not None and material.texture.filename:
        resolved = resolve_mesh_filename(material.texture.filename, urdf_dir)
        material.texture = None if resolved is None else yourdfpy.Texture(filename=resolved)
    if material.name:
        material.name = f"{prefix}_{material.name}"
    return material
