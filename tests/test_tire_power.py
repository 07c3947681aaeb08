"""Power balance of tire traction: at any state, the rate of change of the mechanical energy
equals the power of the actuators minus the dampers' and the tire's dissipation.

The left side comes from Pinocchio alone: ``v . RNEA(q, v, a)`` (no external forces) is the rate
of kinetic plus gravitational energy for the acceleration ``a`` the model computed; the spring
energies' rates are added from the suspension travels and the tire deflections. The right side
comes from the forces the model reports (motor and servo torques, suspension and tire forces,
slip velocities). Their agreement checks that the ground forces entered the dynamics at the
reported contact points, in the right frames, with the right signs.

Energy of the tire's slip: with relaxation, the tangential power ``F . v_slip`` at the contact splits
into a dissipation ``-V (kappa F_long - tana F_lat)`` (``V = swmr.tire.relaxation_speed(Vx)``: ``|Vx|``,
plus a creep below 1 m/s; never positive: each force opposes its slip) and an exchange with the slip states (the tread deflection, ``-sigma F . dz``), which stores
and returns energy; in steady slip (dz = 0) the tangential power is the dissipation alone.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from swmr import tire
from swmr.driver import DriveCommand
from swmr.dynamics import RobotDynamics
from swmr.equilibrium import static_equilibrium
from swmr.frames import rotation_from_euler_xyz
from swmr.maneuver import Scenario
from swmr.model import build_robot
from swmr.params import PAPER, WHEEL_NAMES
from swmr.terrain import Flat, Heightmap

TIRE = dataclasses.replace(PAPER.tire, damping=2e4, rolling_resistance=0.015)


def _robot(steering):
    return dataclasses.replace(PAPER, traction="tire", steering=steering, tire=TIRE)


def _tilted_plane():
    """A plane rising 3 % along x and 2 % along y (bilinear interpolation is exact on it)."""
    x = np.linspace(-20.0, 40.0, 61)
    y = np.linspace(-10.0, 10.0, 21)
    X, Y = np.meshgrid(x, y, indexing="ij")
    return Heightmap(x, y, 0.03 * X + 0.02 * Y, source="tilted plane")


def _state(dyn, rng, t):
    """The equilibrium at rest shaken, the arms on their reference at ``t``: random base,
    suspension, spin and steer rates, slips."""
    dyn.apply_command(DriveCommand(), np.zeros(dyn.model.nv))  # the equilibrium is at rest: motors off
    q, v = static_equilibrium(dyn.__class__(dyn.robot, dyn.scenario.replace(terrain=Flat())), 0.0)
    # on the tilted plane: the base parallel to it, as high above it as on flat ground
    R = rotation_from_euler_xyz(float(np.arctan(0.02)), float(-np.arctan(0.03)), 0.0) if dyn.terrain != Flat() else np.eye(3)
    q[3:7] = pin.Quaternion(R).coeffs()
    q[2] += float(dyn.terrain.height(q[0], q[1]))
    qa, va, _ = dyn.arm_reference(t)
    q[dyn.iq_arm], v[dyn.iv_arm] = qa, va
    v[:6] += rng.normal(0.0, 0.3, 6)
    v[dyn.iv_s] += rng.normal(0.0, 0.2, 4)
    v[dyn.iv_spin] += rng.normal(0.0, 1.0, 4)
    q[dyn.iq_steer] = rng.uniform(-0.3, 0.3, len(dyn.iq_steer))
    v[dyn.iv_steer] = rng.normal(0.0, 0.5, len(dyn.iv_steer))
    z = rng.uniform(-0.15, 0.15, 8)
    command = DriveCommand(wheel_torque=rng.uniform(-8e3, 8e3, 4), steer_angle=0.1,
                           steer_angles=rng.uniform(-0.3, 0.3, 4), locked=False)
    dyn.apply_command(command, v)
    return q, v, z


def _power_terms(dyn, t, q, v, z):
    """``(energy rate from Pinocchio, actuator power, damper loss, slip dissipation, slip-state
    exchange)`` [W] at one state, and the slip dissipation per wheel."""
    robot, model, params = dyn.robot, dyn.model, dyn.params
    ev = dyn.evaluate(t, q, v, z)
    tires = ev.tires
    data = model.createData()
    kinetic_and_gravity = float(v @ pin.rnea(model, data, q, v, ev.a))
    s, sd = q[dyn.iq_s], v[dyn.iv_s]
    sus = params.suspension
    spring = ev.suspension - sus.damping * sd  # preload + k s (+ bump stop): the elastic part
    in_contact = tires.penetration > 0.0
    tire_spring = np.where(in_contact, params.tire.stiffness * tires.penetration, 0.0)
    energy_rate = kinetic_and_gravity + float(spring @ sd) + float(tire_spring @ tires.penetration_rate)

    spin = v[dyn.iv_spin]
    arm_rates = v[robot.arm_idx_v]
    steer_rates = np.zeros(4)
    steer_rates[dyn.steer_wheels] = v[dyn.iv_steer]
    actuators = float(dyn.command.wheel_torque @ spin) + float(ev.tau_arm @ arm_rates) + float(ev.steer_torque @ steer_rates)
    # tire radial damping: the normal force minus its spring part, against the penetration rate
    radial_loss = float((tires.normal_force - tire_spring) @ tires.penetration_rate)
    damper_loss = float(sus.damping * sd @ sd) + radial_loss
    pin.forwardKinematics(model, data, q, v)
    rolling = 0.0
    for i, w in enumerate(WHEEL_NAMES):
        jid = robot.wheels[w].spin.joint_id
        R = data.oMi[jid].rotation
        rolling += float(tires.rolling_moment[i] * (R[:, 1] @ (R @ data.v[jid].angular)))
    vx = tire.relaxation_speed(tires.forward_speed)  # |Vx|, plus the creep below 1 m/s
    kappa, tana = z[:4], z[4:]
    dissipation = -vx * kappa * tires.long_force + vx * tana * tires.lat_force
    tangential = tires.long_force * tires.slip_velocity[:, 0] + tires.lat_force * tires.slip_velocity[:, 1]
    exchange = tangential - dissipation
    return energy_rate, actuators, damper_loss, rolling, float(dissipation.sum()), float(exchange.sum()), dissipation


TERRAINS = {"flat": Flat(), "tilted plane": _tilted_plane()}


@pytest.mark.parametrize("steering", ["ackermann", "skid"])
@pytest.mark.parametrize("terrain", list(TERRAINS))
def test_energy_rate_equals_actuator_power_minus_losses(steering, terrain):
    """dE/dt (Pinocchio's RNEA + spring rates) = motors + arms + steering servos - dampers + rolling
    resistance + slip dissipation + slip-state exchange, at 12 random states each."""
    paper = Scenario.paper()
    sc = paper.replace(name="power", robot=_robot(steering), terrain=TERRAINS[terrain],
                       maneuver=paper.maneuver)
    dyn = RobotDynamics(build_robot(sc.robot), sc)
    rng = np.random.default_rng(11)
    for k in range(12):
        t = 2.0 + 0.3 * k  # the arms move (the quintic runs from 2 s to 6 s)
        q, v, z = _state(dyn, rng, t)
        rate, act, loss, rolling, diss, exchange, _ = _power_terms(dyn, t, q, v, z)
        scale = abs(rate) + abs(act) + abs(loss) + abs(rolling) + abs(diss) + abs(exchange)
        # 1e-9 relative: every term is computed in floating point from the same state; the
        # identity is exact, the residue is round-off of sums of ~1e6 W terms
        assert abs(rate - (act - loss + rolling + diss + exchange)) <= 1e-9 * scale, (k, rate, act, loss, diss)
        assert abs(act) > 1e3 and abs(diss) > 1e3  # the terms are not trivially zero
        assert np.all(dyn.evaluate(t, q, v, z).tires.normal_force > 0.0)  # all four wheels on the ground


def test_slip_dissipation_is_never_positive():
    """The tire's slip dissipation -V (kappa F_long - tana F_lat) is <= 0 at every wheel, over
    200 random states with slips of either sign (each force opposes its own slip)."""
    sc = Scenario.paper().replace(name="power", robot=_robot("ackermann"), terrain=Flat())
    dyn = RobotDynamics(build_robot(sc.robot), sc)
    rng = np.random.default_rng(5)
    q0, v0 = static_equilibrium(dyn, 0.0)
    for _ in range(200):
        v = v0.copy()
        v[:6] += rng.normal(0.0, 1.0, 6)
        z = rng.uniform(-1.5, 1.5, 8)
        dyn.apply_command(DriveCommand(), v)
        *_, per_wheel = _power_terms(dyn, 0.0, q0, v, z)
        assert np.all(per_wheel <= 0.0), per_wheel
