"""The derived channels of the data contract (issue 15), from the recorded samples.

Per wheel the suspension travel and rate, the tire deflection, the contact flag and (paper
traction) the contact point; the base's linear acceleration, angular velocity and angular
acceleration in the world; each arm's tip pose; each named base point's acceleration
(:attr:`swmr.maneuver.Scenario.base_points`). :func:`swmr.result.channel_columns` names them
with their units; :func:`swmr.simulate.contract_table` puts them in the table. Both engines
record the same inputs (the state, its acceleration and the evaluation's wheel centres, ground
heights and tire forces), so the channels are one computation for both.

Pinocchio's free-flyer velocity ``v[:6]`` and acceleration ``a[:6]`` are the base's spatial
velocity and its derivative, in the base frame. The classical acceleration of the base origin
(the base CM) in the world is ``R (a_lin + w x v_lin)``, the angular velocity ``R w`` and,
since ``d(R w)/dt = R (w x w + dw/dt)``, the angular acceleration ``R dw/dt``
(Featherstone, *Rigid Body Dynamics Algorithms*, 2008, section 2.11: spatial against classical
acceleration); these are computed by :func:`swmr.frames.nudot_from_a` and
:func:`swmr.frames.nu_from_v` on the stacks, the one place where the two conventions meet. A point fixed to the base at ``r``
(world, from the CM) accelerates by ``a_cm + alpha x r + w x (w x r)``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from swmr.frames import base_rotation, euler_xyz, nu_from_v, nudot_from_a, rotate
from swmr.params import WHEEL_NAMES


WHEEL_BLOCK = 12
"""Values per sample the recorder keeps for these channels: per wheel (FR, FL, BR, BL) the
tire deflection, then the wheel-centre x, then its y (:func:`wheel_values`)."""


def wheel_values(centre: np.ndarray, ground: np.ndarray, radius: float, penetration=None) -> np.ndarray:
    """The :data:`WHEEL_BLOCK` values of one sample: ``[deflection (4), centre x (4), centre y (4)]``.

    Args:
        centre: World wheel centres, ``(4, 3)`` [m] (or a stack ``(n, 4, 3)``, then every
            argument and the result get the leading ``n``).
        ground: Ground height under each wheel centre, ``(4,)`` [m].
        radius: Wheel radius [m].
        penetration: With tire traction, the tire law's penetration per wheel (the disc's depth below
            the terrain plane, :class:`swmr.traction.TireState`), ``(4,)`` [m]; None: paper traction,
            whose law takes ``ground + radius - centre z`` (:func:`swmr.forces.tire_force`).

    The deflection is the penetration where it is > 0, else 0 (in the air); NaN stays NaN.
    """
    pen = ground + radius - centre[..., 2] if penetration is None else np.asarray(penetration, dtype=float)
    return np.concatenate((np.maximum(pen, 0.0), centre[..., 0], centre[..., 1]), axis=-1)


def channel_values(robot, R: np.ndarray, q: np.ndarray, v: np.ndarray, a: np.ndarray, wheels: np.ndarray,
                   ground: np.ndarray, tire: np.ndarray, tire_traction: bool, base_points: dict) -> dict[str, np.ndarray]:
    """Column name -> values ``(n,)`` of the channels of :func:`swmr.result.channel_columns`, in its order.

    Args:
        robot: The :class:`swmr.model.Robot` simulated.
        R: Base rotations base -> world, ``(n, 3, 3)``.
        q, v, a: Pinocchio's configurations ``(n, nq)``, velocities and accelerations ``(n, nv)``.
        wheels: ``(n, WHEEL_BLOCK)`` of :func:`wheel_values`.
        ground: Ground height under each wheel centre, ``(n, 4)`` [m].
        tire: Tire force per wheel, ``(n, 4)`` [N].
        tire_traction: True: the contact point columns are the tire's own (not made here).
        base_points: Name -> position in the base frame from the CM, [m].
    """
    cols: dict[str, np.ndarray] = {}
    travel, rate = q[:, robot.suspension_idx_q], v[:, robot.suspension_idx_v]
    for i, w in enumerate(WHEEL_NAMES):
        cols[f"susp_travel_{w}"] = travel[:, i]
        cols[f"susp_rate_{w}"] = rate[:, i]
        cols[f"tire_deflection_{w}"] = wheels[:, i]
        cols[f"contact_{w}"] = np.where(np.isnan(tire[:, i]), np.nan, (tire[:, i] > 0.0).astype(float))
    if not tire_traction:
        for i, w in enumerate(WHEEL_NAMES):
            cols[f"contact_x_{w}"] = wheels[:, 4 + i]
            cols[f"contact_y_{w}"] = wheels[:, 8 + i]
            cols[f"contact_z_{w}"] = ground[:, i]
    nudot = nudot_from_a(q, v, a)
    acc, alpha = nudot[:, 0:3], nudot[:, 3:6]
    omega = nu_from_v(q, v)[:, 3:6]
    for name, x in (("base_a", acc), ("base_w", omega), ("base_alpha", alpha)):
        for k, c in enumerate("xyz"):
            cols[f"{name}{c}"] = x[:, k]
    for arm, (position, rpy) in tip_poses(robot, q).items():
        for k, c in enumerate("xyz"):
            cols[f"{arm}_tip_{c}"] = position[:, k]
        for k, c in enumerate(("roll", "pitch", "yaw")):
            cols[f"{arm}_tip_{c}"] = rpy[:, k]
    for name, r_base in base_points.items():
        r = rotate(R, np.broadcast_to(np.asarray(r_base, dtype=float), (len(R), 3)))
        point = acc + np.cross(alpha, r) + np.cross(omega, np.cross(omega, r))
        for k, c in enumerate("xyz"):
            cols[f"{name}_a{c}"] = point[:, k]
    return cols


def tip_poses(robot, q: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Arm name -> (tip position ``(n, 3)`` [m], tip (roll, pitch, yaw) ``(n, 3)`` [rad]) in the world,
    of the frame ``<arm>_tip`` (:attr:`swmr.model.ArmRef.tip_frame_id`), arms in params order.

    A row of ``q`` that is not finite (a diverged run's last sample) gives NaN."""
    model = robot.model
    data = model.createData()
    arms = [(arm.name, robot.arms[arm.name].tip_frame_id) for arm in robot.params.arms]
    n = len(q)
    pos = {name: np.full((n, 3), np.nan) for name, _ in arms}
    rot = {name: np.full((n, 3, 3), np.nan) for name, _ in arms}
    for i in range(n):
        qi = q[i]
        if not np.all(np.isfinite(qi)):
            continue
        pin.framesForwardKinematics(model, data, qi)
        for name, fid in arms:
            M = data.oMf[fid]
            pos[name][i] = M.translation
            rot[name][i] = M.rotation
    return {name: (pos[name], euler_xyz(rot[name])) for name, _ in arms}


def disc_deflection(centre: np.ndarray, axle: np.ndarray, contact: np.ndarray, radius: float) -> np.ndarray:
    """Tire traction's deflection ``max(pen, 0)`` [m] from the wheel centre ``c``, the unit axle ``a``
    and the contact point ``p`` (world, ``(..., 3)`` [m]), without the terrain.

    :mod:`swmr.tire` puts ``p = c - R u + pen n`` with ``u`` the unit direction of ``n`` across the
    axle and ``nu = |n - (n . a) a|``. So ``d = p - c`` has ``d . a = pen (n . a)`` and, across the axle,
    ``|d_perp| = R - pen nu``: with ``L = R - |d_perp|``, ``pen = sign(L) sqrt(L^2 + (d . a)^2)``
    (``nu^2 + (n . a)^2 = 1``). ``|d| < R`` exactly when ``pen > 0`` (``|d|^2 = R^2 - 2 R pen nu + pen^2``);
    elsewhere (in the air, or the wheel lying flat high up, whose contact is the ground under its
    centre) the deflection is 0. NaN stays NaN.
    """
    d = np.asarray(contact, dtype=float) - np.asarray(centre, dtype=float)
    along = np.sum(d * axle, axis=-1)
    across = np.linalg.norm(d - along[..., None] * axle, axis=-1)
    pen = np.hypot(radius - across, along)
    inside = np.linalg.norm(d, axis=-1) < radius
    return np.where(np.isnan(pen), np.nan, np.where(inside, pen, 0.0))


def channels_of_table(robot, q: np.ndarray, v: np.ndarray, a: np.ndarray, df) -> dict[str, np.ndarray]:
    """The derived channels (no base points: a table without them names none) of a table written
    before they were recorded, rebuilt from what it holds: :func:`channel_values` of the state
    ``q, v, a`` (``(n, nq)``, ``(n, nv)``) and, per wheel W, the columns ``wheel_z_W``, ``terrain_W``,
    ``tire_force_W`` (and, with tire traction, the contact point ``contact_x_W``.. of the tire),
    the wheel centres' x, y (and the axles) by forward kinematics of ``q``.

    The recorder takes the same inputs from the evaluation of each sample, so the rebuilt columns
    are the recorded ones up to rounding (the wheel centres: Pinocchio's placements against the
    dynamics' own sums, ~1e-16 m).
    """
    model = robot.model
    data = model.createData()
    tire_traction = robot.params.traction == "tire"
    radius = robot.params.wheel.radius
    n = len(q)
    col = lambda name: np.column_stack([df[f"{name}_{w}"].to_numpy(dtype=float) for w in WHEEL_NAMES])  # noqa: E731
    ground, tire = col("terrain"), col("tire_force")
    centre, axle = np.full((n, 4, 3), np.nan), np.full((n, 4, 3), np.nan)
    for i in range(n):
        if not np.all(np.isfinite(q[i])):
            continue
        pin.framesForwardKinematics(model, data, q[i])
        for k, w in enumerate(WHEEL_NAMES):
            if tire_traction:  # where swmr.traction takes the wheel: its spin joint
                M = data.oMi[robot.wheels[w].spin.joint_id]
                axle[i, k] = M.rotation[:, 1]
            else:
                M = data.oMf[robot.wheels[w].frame_id]
            centre[i, k] = M.translation
    if tire_traction:
        contact = np.stack([col(f"contact_{c}") for c in "xyz"], axis=-1)
        penetration = disc_deflection(centre, axle, contact, radius)
    else:
        centre[:, :, 2] = col("wheel_z")  # the height the recorder took (and the tire law used)
        penetration = None
    wheels = wheel_values(centre, ground, radius, penetration)
    return channel_values(robot, base_rotation(q), q, v, a, wheels, ground, tire, tire_traction, {})
