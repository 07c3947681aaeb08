"""The compiled tire traction (swmr.compiled.tire) against the readable reference (swmr.tire,
swmr.traction): every per-wheel quantity, the spin joints' fext, and the generalized forces J^T f
in closed form against Pinocchio's RNEA with that fext, at random states of tire-traction robots
(Ackermann and skid steering) on every built-in terrain kind; the wheel in the air, locked
wheels, zero speed, NaN states, the contact search on heightmap ridges, and the errors.

Tolerance: 1e-12 of each quantity's scale (its largest magnitude over the wheels). The kernels
evaluate the reference's formulas in the same order; what may differ is rounding (numpy's
vectorised sin/atan/tanh against libm's scalar ones, 3-term dot products in BLAS, and, on the
path from (q, v, z) alone, the wheel kinematics in closed form against Pinocchio's and J^T f
summed in another order than RNEA's backward pass). Measured (the same seeds): at most 1.2e-15
from Pinocchio's kinematics; 4.5e-14 from the state alone (a wheel centre tens of metres out,
rounded differently by an ulp, moves the penetration, and the tire is stiff: 4.5e6 N/m).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from swmr import tire as tire_law
from swmr.compiled import tire as ct
from swmr.compiled.terrain import pack_terrain
from swmr.errors import SwmrError
from swmr.model import build_robot
from swmr.params import PAPER
from swmr.terrain import Bump, Flat, Heightmap, PaperTerrain, TerrainOutOfBounds
from swmr.tire import ContactNotFound
from swmr.traction import TireState, TireTraction

RTOL = 1e-12  # of each quantity's scale: only rounding differs (module docstring)
TIRE = dataclasses.replace(PAPER.tire, damping=2e4, rolling_resistance=0.015)  # every term of the law active


def _heightmap():
    """Bumpy bilinear cells of 0.5 m (convex edges between them: the edge search) with a friction grid."""
    rng = np.random.default_rng(7)
    x = np.arange(-10.0, 60.01, 0.5)
    y = np.arange(-8.0, 8.01, 0.5)
    z = rng.normal(0.0, 0.04, (x.size, y.size))
    mu = rng.uniform(0.4, 1.1, (x.size, y.size))
    return Heightmap(x, y, z, mu=mu, source="bumpy cells")


TERRAINS = {
    "flat": Flat(level=0.1, mu=0.9),
    "paper": PaperTerrain(),
    "bump": Bump(start=2.0, length=4.0, bump_height=0.15),  # R k <= 0.1: the search converges
    "heightmap": _heightmap(),
}
X_RANGE = {"flat": (-5.0, 5.0), "paper": (0.0, 30.0), "bump": (-2.0, 6.0), "heightmap": (0.0, 45.0)}


@pytest.fixture(scope="module", params=["ackermann", "skid"])
def robot(request):
    return build_robot(dataclasses.replace(PAPER, traction="tire", steering=request.param, tire=TIRE))


def _spin_idx_q(robot):
    return [robot.model.joints[robot.wheels[w].spin.joint_id].idx_q for w in robot.wheels]


def _random_state(robot, terrain, rng, x_range, *, lift=0.0):
    """A random state near the ground: base pose (yaw, roll, pitch), suspensions, steering, spin
    angles, arms at home; each wheel's centre about a radius above the ground, some in the air
    (the gap from -3 cm to +1 cm, ``lift`` [m] added); random rates and slips (beyond the peaks)."""
    model = robot.model
    q = robot.home_configuration()
    q[0], q[1] = rng.uniform(*x_range), rng.uniform(-1.0, 1.0)
    R = pin.rpy.rpyToMatrix(*rng.uniform(-0.05, 0.05, 2), rng.uniform(-0.6, 0.6))
    q[3:7] = pin.Quaternion(R).coeffs()
    q[robot.suspension_idx_q] = rng.uniform(-0.05, 0.05, 4)
    q[robot.steer_idx_q] = rng.uniform(-0.3, 0.3, len(robot.steer_idx_q))
    for iq in _spin_idx_q(robot):
        phi = rng.uniform(-math.pi, math.pi)
        q[iq], q[iq + 1] = math.cos(phi), math.sin(phi)
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    gaps = []
    for w in robot.wheels.values():
        c = data.oMi[w.spin.joint_id].translation
        gaps.append(c[2] - float(terrain.height(c[0], c[1])))
    q[2] += robot.params.wheel.radius - np.mean(gaps) + rng.uniform(-0.03, 0.01) + lift
    v = rng.normal(0.0, 0.3, model.nv)
    v[0] += rng.uniform(-2.0, 8.0)
    v[robot.suspension_idx_v] = rng.normal(0.0, 0.2, 4)
    v[robot.spin_idx_v] = rng.normal(v[0] / robot.params.wheel.radius, 3.0, 4)
    z = rng.uniform(-0.4, 0.4, 8)
    return q, v, z


def _fext(model):
    f = pin.StdVec_Force()
    for _ in range(model.njoints):
        f.append(pin.Force.Zero())
    return f


def _close(name, got, ref, floor=1e-300):
    """Equal to RTOL of the quantity's scale (NaN where the reference is NaN)."""
    got, ref = np.asarray(got, float), np.asarray(ref, float)
    nan = np.isnan(ref)
    assert np.array_equal(nan, np.isnan(got)), f"{name}: NaN at {np.isnan(got)} against {nan}"
    if nan.all():
        return
    scale = max(float(np.max(np.abs(ref[~nan]))), floor)
    err = float(np.max(np.abs(got[~nan] - ref[~nan])))
    assert err <= RTOL * scale, f"{name}: off by {err:.3g}, scale {scale:.3g}"


def _same_state(got: TireState, ref: TireState):
    for field in dataclasses.fields(TireState):
        _close(field.name, getattr(got, field.name), getattr(ref, field.name))


def _compare(robot, terrain, q, v, z):
    """The compiled traction (from Pinocchio's kinematics, and from (q, v, z) alone) against
    TireTraction.evaluate at one state. Returns the reference TireState, or None where the
    reference raises (then the compiled one must raise the same error, with the same message)."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q, v)
    ref_fext, got_fext = _fext(model), _fext(model)
    comp = ct.CompiledTireTraction.build(robot, terrain)
    assert comp is not None
    try:
        ref = TireTraction(robot, terrain).evaluate(data, v, z, ref_fext)
    except SwmrError as err:  # e.g. the search does not converge in a concave cell: the same error
        for call in (lambda: comp.evaluate(data, v, z), lambda: comp.generalized(q, v, z)):
            with pytest.raises(type(err)) as got:
                call()
            assert str(got.value) == str(err)
        return None
    _same_state(comp.evaluate(data, v, z, got_fext), ref)
    for w, jid in zip(robot.wheels, comp.spin_joint):
        _close(f"fext {w}", got_fext[jid].vector, ref_fext[jid].vector)
    # from the state alone: closed-form kinematics, and J^T f with no fext
    tau = comp.generalized(q, v, z).copy()
    _same_state(comp.state(), ref)
    a = np.random.default_rng(3).normal(0.0, 1.0, model.nv)
    with_fext = pin.rnea(model, data, q, v, a, ref_fext)
    without = pin.rnea(model, data, q, v, a)
    if np.all(np.isfinite(with_fext)):
        _close("J^T f", without - with_fext, tau, floor=1.0)
    return ref


@pytest.mark.parametrize("name", list(TERRAINS))
def test_equal_to_the_reference_at_random_states(robot, name):
    """24 random states per terrain and steering: every TireState field, the fext of the spin joints
    and J^T f (rnea(q, v, a) - rnea(q, v, a, fext)) to 1e-12 of their scale; some wheels in
    contact and some in the air among them (a state where the reference's contact search fails,
    in a concave heightmap cell, must fail alike, with its message: at most a few of them)."""
    terrain = TERRAINS[name]
    rng = np.random.default_rng(list(TERRAINS).index(name))
    touching = airborne = failed = 0
    for _ in range(24):
        q, v, z = _random_state(robot, terrain, rng, X_RANGE[name])
        ref = _compare(robot, terrain, q, v, z)
        if ref is None:
            failed += 1
            continue
        touching += int(np.sum(ref.normal_force > 0.0))
        airborne += int(np.sum(ref.penetration <= 0.0))
    assert touching > 20 and airborne > 5 and failed <= 4, (touching, airborne, failed)


def test_the_wheels_in_the_air(robot):
    """Lifted 1 m: every force and moment exactly 0 in both (the slips still relax: dz equal)."""
    terrain = TERRAINS["paper"]
    q, v, z = _random_state(robot, terrain, np.random.default_rng(11), X_RANGE["paper"], lift=1.0)
    ref = _compare(robot, terrain, q, v, z)
    comp = ct.CompiledTireTraction.build(robot, terrain)
    comp.generalized(q, v, z)
    assert np.all(ref.normal_force == 0.0) and np.all(comp.state().force == 0.0) and np.all(comp.tau == 0.0)


def test_locked_wheels_zero_speed_and_zero_slip(robot):
    """Locked wheels (spin rates 0, sliding at 6 m/s, kappa = -1), the robot at rest (v = 0: the
    creep blend), at rest with zero slips (the s = 0 limit B C D), and a NaN state (NaN out,
    where the reference has NaN)."""
    terrain = TERRAINS["heightmap"]
    rng = np.random.default_rng(5)
    q, v, z = _random_state(robot, terrain, rng, X_RANGE["heightmap"])
    v_locked = v.copy()
    v_locked[0] = 6.0
    v_locked[robot.spin_idx_v] = 0.0
    z_locked = z.copy()
    z_locked[:4] = -1.0
    _compare(robot, terrain, q, v_locked, z_locked)
    _compare(robot, terrain, q, np.zeros_like(v), z)
    ref = _compare(robot, terrain, q, np.zeros_like(v), np.zeros(8))
    assert np.all(ref.long_force == 0.0) and np.all(ref.lat_force == 0.0)
    v_nan = v.copy()
    v_nan[robot.spin_idx_v[0]] = math.nan  # one wheel's spin rate: its rolling moment NaN
    q_flat = q.copy()
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q_flat, v_nan)
    ref = TireTraction(robot, Flat()).evaluate(data, v_nan, z, _fext(model))
    got = ct.CompiledTireTraction.build(robot, Flat()).evaluate(data, v_nan, z)
    _same_state(got, ref)


def test_slip_law_kernels_equal_swmr_tire():
    """slip_forces_kernel and slip_rates_kernel against swmr.tire.slip_forces / slip_rates on a grid
    of slips (through 0, beyond both peaks), loads, frictions and speeds (through 0 and the creep
    blend's end at 1 m/s), two tires."""
    sharp = dataclasses.replace(TIRE, long_B=14.0, long_C=1.6, long_E=-0.5, lat_B=12.0, lat_C=1.3)
    grid = np.array([-3.0, -1.0, -0.2, -1e-3, 0.0, 1e-9, 0.05, 0.15, 0.6, 2.5])
    speeds = np.array([-9.0, -1.0, -0.3, 0.0, 1e-6, 0.999, 1.0, 4.0])
    for t in (TIRE, sharp):
        params = dataclasses.replace(PAPER, traction="tire", tire=t)
        tp = ct.pack_tire(params)
        K, A = np.meshgrid(grid, grid, indexing="ij")
        K, A = K.ravel(), A.ravel()
        for fz, mu in ((0.0, 0.8), (6.7e4, 0.8), (2e5, 1.2)):
            f_long, f_lat = tire_law.slip_forces(K, A, fz, mu, t)
            got = np.array([ct.slip_forces_kernel(k, a, fz, mu, tp) for k, a in zip(K, A)])
            _close("F_long", got[:, 0], f_long, floor=1.0)
            _close("F_lat", got[:, 1], f_lat, floor=1.0)
        for vx in speeds:
            vsx, vsy = 0.3 * vx - 0.1, -0.2 * vx + 0.05
            dk, da = tire_law.slip_rates(K, A, vx, vsx, vsy, t)
            got = np.array([ct.slip_rates_kernel(k, a, vx, vsx, vsy, tp) for k, a in zip(K, A)])
            _close("dkappa", got[:, 0], dk)
            _close("dtana", got[:, 1], da)


def test_contact_kernel_on_heightmap_ridges():
    """contact_kernel against swmr.tire.contact_point at 400 random wheel poses on a heightmap of
    coarse, steep cells (the disc rests on convex edges: the edge search, counted in the reference,
    finds 15), and on the paper terrain; every field of the Contact to 1e-12 (where the
    reference does not converge, in a concave cell, the kernel says so too)."""
    rng = np.random.default_rng(2)
    x = np.arange(0.0, 20.01, 1.0)
    y = np.arange(-5.0, 5.01, 1.0)
    ridges = Heightmap(x, y, rng.normal(0.0, 0.25, (x.size, y.size)), source="ridges")
    edges = failed = 0
    original = tire_law._edge_contact

    def counting(*args):
        nonlocal edges
        found = original(*args)
        edges += found is not None
        return found

    tire_law._edge_contact = counting
    try:
        for terrain in (ridges, PaperTerrain()):
            packed = pack_terrain(terrain)
            out = np.empty(13)
            for _ in range(200):
                cx, cy = rng.uniform(3.0, 17.0), rng.uniform(-3.0, 3.0)
                axle = np.array([rng.normal(0, 0.15), 1.0, rng.normal(0, 0.15)])
                axle = axle / np.linalg.norm(axle) * rng.uniform(0.5, 2.0)  # normalised inside
                cz = float(terrain.height(cx, cy)) + 0.5 + rng.uniform(-0.05, 0.05)
                status, _, _ = ct.contact_kernel(packed.kind, packed.p, packed.gx, packed.gy, packed.gz, cx, cy, cz,
                                                 *axle, 0.5, 1e-12, 20, out)
                try:
                    ref = tire_law.contact_point(terrain, (cx, cy, cz), axle, 0.5)
                except ContactNotFound:  # slow contraction in a concave cell: the kernel fails alike
                    assert status == ct.NOT_CONVERGED
                    failed += 1
                    continue
                assert status == ct.OK
                for name, got, want in (("point", out[0:3], ref.point), ("normal", out[3:6], ref.normal),
                                        ("penetration", out[6:7], [ref.penetration]),
                                        ("heading", out[7:10], ref.heading), ("lateral", out[10:13], ref.lateral)):
                    _close(name, got, want, floor=1.0)
    finally:
        tire_law._edge_contact = original
    assert edges >= 10 and failed < 20, (edges, failed)  # 15 edges, 1 failure with this seed


def _rolled(robot, terrain, height):
    """The robot rolled 90 deg (axles vertical: the wheels lie flat), its base ``height`` [m] up."""
    q = robot.home_configuration((10.0, 0.0, height))
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(math.pi / 2, 0.0, 0.0)).coeffs()
    return q, np.zeros(robot.model.nv), np.zeros(8)


def test_wheels_lying_flat_and_off_the_map(robot):
    """Axles vertical far above the ground: the substitute contact below the centre, equal to the
    reference. Axles vertical near the ground: ContactNotFound with the reference's message. Off a
    heightmap: TerrainOutOfBounds with the reference's message. Both paths (kinematics, state)."""
    flat = TERRAINS["flat"]  # the normal exactly along the vertical axles
    q, v, z = _rolled(robot, flat, 4.0)
    ref = _compare(robot, flat, q, v, z)
    assert np.all(ref.penetration < 0.0)
    model = robot.model
    data = model.createData()
    for terrain, q, error in ((flat, _rolled(robot, flat, 0.4)[0], ContactNotFound),
                              (TERRAINS["heightmap"], robot.home_configuration((80.0, 0.0, 0.0)), TerrainOutOfBounds)):
        pin.forwardKinematics(model, data, q, v)
        with pytest.raises(error) as expected:
            TireTraction(robot, terrain).evaluate(data, v, z, _fext(model))
        comp = ct.CompiledTireTraction.build(robot, terrain)
        for call in (lambda c=comp: c.evaluate(data, v, z), lambda c=comp, q=q: c.generalized(q, v, z)):
            with pytest.raises(type(expected.value)) as got:
                call()
            assert str(got.value) == str(expected.value)


def test_built_only_for_what_the_kernels_cover():
    """None for a terrain that is not a built-in kind (a subclass) and for paper traction."""

    class Tilted(Flat):
        pass

    tire_robot = build_robot(dataclasses.replace(PAPER, traction="tire"))
    assert ct.CompiledTireTraction.build(tire_robot, Tilted()) is None
    assert ct.CompiledTireTraction.build(build_robot(PAPER), Flat()) is None
    assert ct.CompiledTireTraction.build(tire_robot, Flat()) is not None


# --- the compiled tire integrator (swmr.compiled.tire_step) ---------------------------------------

def _dynamics(steering, terrain, prescribed=True):
    from swmr.dynamics import RobotDynamics
    from swmr.maneuver import Scenario

    sc = Scenario.paper().replace(robot=dataclasses.replace(PAPER, traction="tire", steering=steering, tire=TIRE),
                                  terrain=terrain, prescribed_arms=prescribed)
    robot = build_robot(sc.robot)
    return RobotDynamics(robot, sc), RobotDynamics(robot, sc)


def _same_evaluation(got, ref):
    for name in ("a", "tau_arm", "wheel_centre", "ground", "suspension", "tire", "drive", "z", "steer", "steer_torque"):
        _close(name, getattr(got, name), getattr(ref, name), floor=1e-9)
    _same_state(got.tires, ref.tires)


@pytest.mark.parametrize("steering", ["ackermann", "skid"])
@pytest.mark.parametrize("name, prescribed", [("paper", True), ("heightmap", True), ("bump", False)])
def test_tire_integrator_equals_the_python_one(steering, name, prescribed):
    """CompiledTireIntegrator against swmr.simulate.Integrator at 6 random states with random driver
    commands (motor torques, steer angles), then locked: rates, evaluate (every Evaluation and
    TireState field) and one 5 ms step (q, v, z), to 1e-12 of each quantity's scale; the arms
    prescribed or computed-torque."""
    from swmr.compiled.tire_step import CompiledTireIntegrator
    from swmr.driver import DriveCommand
    from swmr.simulate import Integrator

    terrain = TERRAINS[name]
    d_ref, d_got = _dynamics(steering, terrain, prescribed)
    ref, got = Integrator(d_ref), CompiledTireIntegrator(d_got)
    rng = np.random.default_rng(17)
    for k in range(8):
        q, v, z = _random_state(d_ref.robot, terrain, rng, X_RANGE[name])
        command = DriveCommand(wheel_torque=rng.uniform(-8e3, 8e3, 4), steer_angle=0.1,
                               steer_angles=rng.uniform(-0.3, 0.3, 4), locked=k >= 6)
        v_ref, v_got = v.copy(), v.copy()
        d_ref.apply_command(command, v_ref)
        d_got.apply_command(command, v_got)
        t = rng.uniform(0.0, 10.0)
        a_ref, dz_ref = ref.rates(t, q, v_ref, z)
        a_got, dz_got = got.rates(t, q, v_got, z)
        _close("a", a_got, a_ref)
        _close("dz", dz_got, dz_ref)
        _same_evaluation(got.evaluate(t, q, v_got, z), ref.evaluate(t, q, v_ref, z))
        for label, x, y in zip("qvz", got.step(t, q, v_got, 5e-3, a_got, z, dz_got),
                               ref.step(t, q, v_ref, 5e-3, a_ref, z, dz_ref)):
            _close(f"step {label}", x, y)
    assert d_got.locked and got.describe()["engine"] == "compiled"


def _runs(sc):
    from swmr.simulate import simulate

    return simulate(sc, engine="python"), simulate(sc, engine="compiled")


def _level_then_bumpy():
    """A heightmap level up to x = 2.5 m (a tire run starts in equilibrium on level ground), bumpy
    0.5 m cells beyond, with a friction grid."""
    rng = np.random.default_rng(8)
    x = np.arange(-10.0, 30.01, 0.5)
    y = np.arange(-8.0, 8.01, 0.5)
    z = np.where(x[:, None] > 2.5, rng.normal(0.0, 0.02, (x.size, y.size)), 0.0)
    return Heightmap(x, y, z, mu=rng.uniform(0.5, 1.0, (x.size, y.size)), source="level, then bumpy")


RUN_TOLERANCE = {"paper": 1e-9, "brake": 1e-9, "skid": 1e-9, "skid on cells": 1e-5}
"""Whole runs, per column, of its scale: rounding differences (the closed-form kinematics against
Pinocchio's, an ulp) carried through the stiff tire and slip dynamics (one state: 1e-12, above);
measured 8.3e-11 (paper, 1 s, tire_long_BR), 7.8e-11 (brake), 6.9e-11 (skid, paper terrain,
0.6 s), 1.4e-13 (skid on cells). On heightmap cells the reference's own contact search is
discontinuous: next to a cell edge, one ulp of a wheel centre flips its edge search (no edge / an
edge contact) and moves the contact by 1.5e-6 m (measured at t = 0.54 s of the "skid on cells" run:
swmr.tire.contact_point at x = 6.497702572675239 and at the next float), so the runs part by ~2e-6
of the scale from there (measured 2.2e-6)."""


@pytest.mark.parametrize("case", list(RUN_TOLERANCE))
def test_tire_runs_equal_the_python_path(case):
    """Whole runs, both engines: the paper manoeuvre with tire traction (1 s), a locked-wheel stop
    (the lock at 0.3 s re-partitions the solve), a skid-steered robot on the paper terrain and onto
    bumpy heightmap cells with a friction grid (0.6 s, the front wheels on them from 0.1 s); every
    numeric column within RUN_TOLERANCE of its scale (its largest magnitude, at least 1 in SI units)."""
    from swmr import standard_maneuvers
    from swmr.maneuver import Scenario

    paper = Scenario.paper()
    tire_robot = dataclasses.replace(paper.robot, traction="tire")
    skid = dataclasses.replace(tire_robot, steering="skid")
    sc = {
        "paper": lambda: paper.replace(name="paper_tire", robot=tire_robot, duration=1.0),
        "brake": lambda: standard_maneuvers.brake(6.0, brake_time=0.3, duration=0.8),
        "skid": lambda: paper.replace(name="skid", robot=skid, duration=0.6),
        "skid on cells": lambda: paper.replace(name="skid", robot=skid, terrain=_level_then_bumpy(), duration=0.6),
    }[case]()
    ref, got = _runs(sc)
    assert ref.info["engine"] == "python" and got.info["engine"] == "compiled"
    a, b = ref.df, got.df
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    for col in a.select_dtypes("number").columns:
        x, y = a[col].to_numpy(float), b[col].to_numpy(float)
        scale = max(float(np.nanmax(np.abs(x))), 1.0)  # at least 1 in SI units: a pitch of ~1e-17 rad is noise
        assert np.array_equal(np.isnan(x), np.isnan(y)), col
        err = float(np.nanmax(np.abs(x - y)))
        assert err <= RUN_TOLERANCE[case] * scale, (col, err, scale)


def test_tire_integrator_refuses_what_it_does_not_cover():
    """unsupported() names the reason: paper traction, a terrain of the user's own."""
    from swmr.compiled.tire_step import CompiledTireIntegrator, unsupported
    from swmr.dynamics import RobotDynamics
    from swmr.maneuver import Scenario

    class Own(Flat):
        pass

    paper = Scenario.paper()
    assert "not tire traction" in unsupported(RobotDynamics(build_robot(paper.robot), paper))
    sc = paper.replace(robot=dataclasses.replace(paper.robot, traction="tire"), terrain=Own())
    dyn = RobotDynamics(build_robot(sc.robot), sc)
    assert "the terrain Own has no compiled query" in unsupported(dyn)
    with pytest.raises(ValueError, match="the compiled tire path cannot run this scenario: the terrain Own"):
        CompiledTireIntegrator(dyn)


def _drivers():
    """Drivers of every kind: the default line, a circle with a lead-in, a double lane change,
    an open-loop fishhook program, skid steering, coasting and braking times."""
    from swmr.driver import DriverParams, ReferencePath, SteeringProgram
    from swmr.maneuver import SpeedProfile
    from swmr.standard_maneuvers import iso3888_2_lanes, lane_change_path

    ackermann = dataclasses.replace(PAPER, traction="tire")
    skid = dataclasses.replace(ackermann, steering="skid")
    speed = SpeedProfile((0.0, 2.0, 5.0), (8.0, 12.0, 4.0))
    circle = ReferencePath.lead_in_circle(40.0, 10.0)
    lanes = lane_change_path(iso3888_2_lanes(3.0), 20.0, 30.0)
    fishhook = SteeringProgram.fishhook(1.0, 0.1, 0.3)
    return [
        (DriverParams(), ackermann, speed),
        (DriverParams(path=circle, coast_time=3.0), ackermann, speed),
        (DriverParams(path=lanes, brake_time=4.0), skid, speed),
        (DriverParams(steering_program=fishhook), ackermann, SpeedProfile.constant(10.0)),
        (DriverParams(steering_program=fishhook, brake_time=2.0), skid, speed),
        (DriverParams(path=circle, speed_ki=50.0), skid, speed),  # a large integral: the torque clips
    ]


@pytest.mark.parametrize("case", range(6))
def test_compiled_driver_equals_the_driver(case):
    """CompiledDriver against swmr.driver.Driver on 300 random inputs along a run (time 0..6 s,
    positions near and off the path, headings, speeds, yaw rates): every DriveCommand field, the
    PI integral after advance and the path errors, to 1e-12 of their scale; a large speed gain
    saturates the torque (anti-windup)."""
    from swmr.compiled.tire_step import CompiledDriver
    from swmr.driver import Driver, DriverInputs

    params, robot, speed = _drivers()[case]
    ref, got = Driver(params, robot, speed), CompiledDriver(params, robot, speed)
    rng = np.random.default_rng(case)
    for t in np.linspace(0.0, 6.0, 300):
        x = 8.0 * t + rng.normal(0.0, 3.0)
        inputs = DriverInputs(t=float(t), x=float(x), y=float(rng.normal(0.0, 4.0)), yaw=float(rng.uniform(-3.2, 3.2)),
                              forward_speed=float(rng.normal(8.0, 4.0)), yaw_rate=float(rng.normal(0.0, 0.3)))
        a, b = ref.command(inputs), got.command(inputs)
        _close("wheel_torque", b.wheel_torque, a.wheel_torque, floor=1.0)
        _close("steer_angles", b.steer_angles, a.steer_angles, floor=1.0)
        _close("steer_angle", [b.steer_angle], [a.steer_angle], floor=1.0)
        assert a.locked == b.locked
        ref.advance(5e-3, inputs)
        got.advance(5e-3, inputs)
        _close("integral", [got.integral], [ref.integral], floor=1.0)
        _close("path errors", got.path_errors(inputs.x, inputs.y, inputs.yaw),
               ref.path_errors(inputs.x, inputs.y, inputs.yaw), floor=1.0)
    twin = CompiledDriver.of(ref)
    assert twin.integral == ref.integral and twin.params is ref.params
