"""Microseconds per recorded output sample, by part, before and after the fast stability row and
the compiled plausibility scan, same run.

Run: ``python benchmarks/bench_record.py [--repeat N] [--samples N] [--no-runs]``.

``swmr.simulate`` spends, at each output sample (every 10 ms of the paper run: 801 samples), on
top of the step: a full ``dyn.evaluate``; the recorder (``_Recorder.record``: the arm-base wrenches
by RNEA, the stability columns, the concatenated row) and ``PlausibilityMonitor.observe``. This
script times each part at states of the paper manoeuvre, with

- before: the readable references, ``stability_row_reference`` (the measures' own objects, a
  ``Data`` per call) and ``PlausibilityMonitor(dyn, compiled=False)`` (every check in Python;
  the pre-kernel code, except that lift-off now returns at once while every wheel is down);
- after: ``stability_row`` (two Pinocchio calls on a kept ``Data``, one numba kernel) and the
  monitor's compiled scan, as ``simulate`` runs them; and, as a proposal for the recorder,
  ``stability_values`` (the same numbers as the recorder's array, the edge as its code: no
  dictionary, no ``encode_text``, no finiteness checks of its own).

The variants are interleaved round by round; each figure is the median over ``--repeat`` rounds
of the mean over the samples. Unless ``--no-runs``, it also times the whole paper run both ways
(the recorder's row made with the reference, the monitor without its kernel), once each, and
prints the real-time factors.
"""

from __future__ import annotations

import argparse
import functools
import platform
import statistics
import time

import numpy as np
import pinocchio as pin

import swmr
import swmr.simulate as sim
from swmr.checks import PlausibilityMonitor
from swmr.dynamics import RobotDynamics
from swmr.result_writer import encode_text
from swmr.stability import measures


def _per_sample(fn, samples):
    t0 = time.perf_counter()
    for s in samples:
        fn(*s)
    return (time.perf_counter() - t0) / len(samples) * 1e6


def _reference_values(robot, q, v, a, contact, tire, heading_moment=0.0):
    """The recorder's stability block as it was made before the fast row: the reference row as a
    dictionary, its edge encoded as text, the recorder's own finiteness checks."""
    tire = np.asarray(tire, dtype=float)
    if not (np.isfinite(q).all() and np.isfinite(v).all() and np.isfinite(a).all() and np.isfinite(tire).all()):
        return np.array([np.nan, np.nan, np.nan, 0.0, float(np.sum(tire > 0.0))])
    row = measures.stability_row_reference(robot, q, v, a, contact, tire, external_moment=(0.0, 0.0, heading_moment))
    code = encode_text("stab_edge", [row["stab_edge"]])[0]
    return np.array([row["stab_fa"], row["stab_mhs"], row["stab_margin"], code, row["wheels_in_contact"]], dtype=float)


def _reference_stability():
    """A context in which ``simulate``'s recorder makes its stability columns with the reference."""

    class _Swap:
        def __enter__(self):
            self.old = sim.stability_values
            sim.stability_values = _reference_values

        def __exit__(self, *exc):
            sim.stability_values = self.old

    return _Swap()


def bench_parts(robot, scenario, *, n_samples, repeat):
    dyn = RobotDynamics(robot, scenario)
    res = sim.simulate(scenario, robot=robot)
    picks = np.linspace(0, len(res.t) - 1, n_samples).round().astype(int)
    states = [(float(res.t[k]), res.q[k], res.v[k]) for k in picks]
    samples = [(t, q, v, dyn.evaluate(t, q, v)) for t, q, v in states]
    rec = sim._Recorder(dyn)
    fast_mon, ref_mon = PlausibilityMonitor(dyn), PlausibilityMonitor(dyn, compiled=False)
    cache = measures._row_cache(robot)

    def row_args(t, q, v, ev):
        contact = np.column_stack((ev.wheel_centre[:, :2], ev.ground))
        return q, v, ev.a, contact, ev.tire, (0.0, 0.0, float(ev.drive[2]))

    row_samples = [row_args(*s) for s in samples]
    swap = _reference_stability()

    def stab_ref(t, q, v, ev):
        with swap:
            rec._stability(q, v, ev)

    def record_ref(t, q, v, ev):
        with swap:
            rec.record(t, q, v, ev)

    def record_fast(t, q, v, ev):
        rec.record(t, q, v, ev)

    def stab_values(t, q, v, ev):  # the recorder's _stability as proposed: stability_values, no text
        if ev.tires is not None:
            contact = ev.tires.contact
        else:
            contact = np.column_stack((ev.wheel_centre[:, :2], ev.ground))
        return measures.stability_values(robot, q, v, ev.a, contact, ev.tire, float(ev.drive[2]))

    parts = {  # name: (before, after); None where the part did not change
        "evaluate (dyn.evaluate)": (lambda t, q, v, ev: dyn.evaluate(t, q, v), None),
        "wrenches (arm_base_wrenches)": (lambda t, q, v, ev: dyn.arm_base_wrenches(q, v, ev.a), None),
        "stability (recorder's _stability)": (stab_ref, lambda t, q, v, ev: rec._stability(q, v, ev)),
        "  proposed: stability_values": (stab_ref, stab_values),
        "monitor (observe)": (lambda *s: ref_mon.observe(*s), lambda *s: fast_mon.observe(*s)),
        "the row (_Recorder.record)": (record_ref, record_fast),
    }
    inner = {  # the fast row's own parts
        "stability_row alone": lambda q, v, a, c, tire, nn: measures.stability_row(robot, q, v, a, c, tire,
                                                                                    external_moment=nn),
        "  computeCentroidalMomentumTimeVariation": lambda q, v, a, *_: pin.computeCentroidalMomentumTimeVariation(
            cache.model, cache.data, q, v, a),
        "  ccrba": lambda q, v, *_: pin.ccrba(cache.model, cache.data_i, q, v),
        "recorder: encode_text of the edge": lambda *_: encode_text("stab_edge", ["FL-BL"]),
    }  # fmt: skip
    times = {name: ([], []) for name in parts}
    inner_times = {name: [] for name in inner}
    for _ in range(repeat):
        for name, (before, after) in parts.items():
            times[name][0].append(_per_sample(before, samples))
            if after is not None:
                times[name][1].append(_per_sample(after, samples))
        for name, fn in inner.items():
            inner_times[name].append(_per_sample(fn, row_samples))
        rec.samples.clear()
    med = {name: tuple(statistics.median(x) if x else None for x in pair) for name, pair in times.items()}

    print(f"\npaper manoeuvre, {n_samples} recorded samples spread over the run, median of {repeat} rounds")
    print(f"  {'part, per sample':<40} {'before us':>10} {'after us':>10} {'ratio':>7}")
    for name, (before, after) in med.items():
        after = before if after is None else after
        note = "" if parts[name][1] is not None else "  (unchanged)"
        print(f"  {name:<40} {before:>10.1f} {after:>10.1f} {before / after:>6.1f}x{note}")
    total_before = med["evaluate (dyn.evaluate)"][0] + med["the row (_Recorder.record)"][0] + med["monitor (observe)"][0]
    total_after = med["evaluate (dyn.evaluate)"][0] + med["the row (_Recorder.record)"][1] + med["monitor (observe)"][1]
    print(f"  {'a sample: evaluate + row + monitor':<40} {total_before:>10.1f} {total_after:>10.1f} "
          f"{total_before / total_after:>6.1f}x")  # fmt: skip
    print(f"\n  {'the fast row and the recorder, parts':<40} {'us':>10}")
    for name, x in inner_times.items():
        print(f"  {name:<40} {statistics.median(x):>10.2f}")
    return med


def bench_runs(robot, scenario):
    """The whole paper run with the references (before) and as it is (after), once each."""
    n_samples = round(scenario.duration / scenario.output_dt) + 1
    sim.simulate(scenario.replace(duration=0.1), robot=robot)  # warm: the kernels are loaded
    old_monitor = sim.PlausibilityMonitor
    swap = _reference_stability()
    try:
        with swap:
            sim.PlausibilityMonitor = functools.partial(PlausibilityMonitor, compiled=False)
            before = sim.simulate(scenario, robot=robot).info
    finally:
        sim.PlausibilityMonitor = old_monitor
    after = sim.simulate(scenario, robot=robot).info
    print(f"\nthe paper run ({scenario.duration:g} s, dt {scenario.dt * 1e3:g} ms, {n_samples} samples), once each")
    print(f"  {'':<12} {'wall s':>8} {'us/step':>9} {'RTF':>7} {'engine':>10}")
    for name, info in (("before", before), ("after", after)):
        print(f"  {name:<12} {info['wall_time']:>8.3f} {info['us_per_step']:>9.1f} {info['real_time_factor']:>7.1f} "
              f"{info.get('engine', '?'):>10}")  # fmt: skip
    saved = before["wall_time"] - after["wall_time"]
    print(f"  saved {saved * 1e3:.0f} ms = {saved / n_samples * 1e6:.0f} us per sample "
          f"({saved / before['wall_time']:.0%} of the run)")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="rounds (median taken), default 5")
    parser.add_argument("--samples", type=int, default=100, help="states of the paper run timed, default 100")
    parser.add_argument("--no-runs", action="store_true", help="skip the two whole paper runs")
    args = parser.parse_args()
    print(f"pinocchio {pin.__version__}, numpy {np.__version__}, python {platform.python_version()}, "
          f"{platform.machine()}")  # fmt: skip
    scenario = swmr.Scenario.paper()
    robot = swmr.build_robot(scenario.robot)
    t0 = time.perf_counter()
    zero = np.zeros(robot.model.nv)
    measures.stability_row(robot, pin.neutral(robot.model), zero, zero, np.zeros((4, 3)), np.zeros(4))
    print(f"first fast row (numba import, kernel from its cache or compiled): {time.perf_counter() - t0:.2f} s")
    bench_parts(robot, scenario, n_samples=args.samples, repeat=args.repeat)
    if not args.no_runs:
        bench_runs(robot, scenario)


if __name__ == "__main__":
    main()
