"""Work-precision of the paper manoeuvre: error against a converged reference vs wall time.

Run: ``python benchmarks/bench_work_precision.py [--dts 1,2.5,5,10,12] [--duration S]
[--ref-factor K] [--unchecked] [--plot PATH] [--json PATH]``.

For each step ``dt`` [ms] and each engine (swmr ``engine="python"``, swmr
``engine="compiled"``, MuJoCo model C), one run of the paper manoeuvre; its error is the
largest deviation over the run, at common output times, from a reference run of the same
model at ``dt_ref = min(dts) / K`` (K = 4 by default: RK4's error falls as dt^4, so the
reference is about 256x more accurate than the finest run):

- base position error [m]: max over the samples of ``|p - p_ref|`` (the base CM, world);
- attitude error [rad]: max of the rotation angle of ``R_ref^T R`` (from the quaternions,
  ``2 atan2(|vec|, |w|)``, accurate for tiny angles).

swmr's two engines share the Python reference (they agree to 1e-12); model C has its own.
The errors are read at samples every ``lcm(dts)``; the wall time is that of a second run
at the same dt recording only its ends (``output_dt = duration``), its loop
(``result.info["wall_time"]``), so that it is the steps' cost, not the samples' (a recorded
sample costs more than a step: ``bench_floor.py``). Beside it, the CPU time of the steps
(``time.process_time``, the run less a one-step run of the same setup: on a shared machine
the wall time counts the other processes too) and its real-time factor. A step that ``swmr.simulate`` refuses (:func:`swmr.simulate.check_step`) is
reported as refused; ``--unchecked`` runs it anyway (with the check switched off), to show
where RK4 itself stops being stable. The plot (matplotlib) goes to ``--plot``, default
``results/bench_work_precision.png`` (``results/`` is not committed).

The largest step the check admits on the output grid (``lcm(dts) / k``, k the smallest
integer that fits) is added to the steps, marked ``*`` (``--no-limit-step``: not). The
real-time factor reported is simulated time / wall time at the largest dt whose errors are
both <= 1e-6 m / 1e-6 rad (target, issue 13: >= 100 on one core).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from fractions import Fraction

import numpy as np
from bench_floor import cpu_per_step

import swmr.simulate as swmr_simulate
from swmr.errors import SimulationDiverged, StepTooLarge
from swmr.maneuver import Scenario
from swmr.model import build_robot

TOL = 1e-6
"""Error bound [m] and [rad] for the real-time factor reported."""

ENGINES = ("swmr python", "swmr compiled", "model C")


def attitude_angle(q_xyzw: np.ndarray, ref_xyzw: np.ndarray) -> np.ndarray:
    """Rotation angle [rad] of ``R_ref^T R`` per row, from unit quaternions (x, y, z, w)."""
    x1, y1, z1, w1 = ref_xyzw.T
    x2, y2, z2, w2 = q_xyzw.T
    # conj(ref) * q
    w = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2
    x = w1 * x2 - x1 * w2 - y1 * z2 + z1 * y2
    y = w1 * y2 + x1 * z2 - y1 * w2 - z1 * x2
    z = w1 * z2 - x1 * y2 + y1 * x2 - z1 * w2
    return 2.0 * np.arctan2(np.sqrt(x * x + y * y + z * z), np.abs(w))


def errors(res, ref) -> tuple[float, float]:
    """Largest base position error [m] and attitude error [rad] of ``res`` against ``ref`` at
    ``res``'s sample times (all of which ``ref`` holds)."""
    index = {round(float(t), 9): i for i, t in enumerate(ref.t)}
    idx = np.array([index[round(float(t), 9)] for t in res.t])
    pos = np.linalg.norm(res.q[:, :3] - ref.q[idx, :3], axis=1)
    att = attitude_angle(res.q[:, 3:7], ref.q[idx, 3:7])
    return float(pos.max()), float(att.max())


def run(engine: str, scenario: Scenario, robot):
    """One run on ``engine`` (:data:`ENGINES`); the Result, or the reason it did not finish."""
    try:
        if engine == "model C":
            from swmr.crosscheck.mujoco import simulate_mujoco

            return simulate_mujoco(scenario)
        return swmr_simulate.simulate(scenario, robot=robot, engine=engine.split()[1])
    except StepTooLarge:
        return "refused (StepTooLarge)"
    except SimulationDiverged as err:
        return f"diverged at t = {err.time:.3g} s"


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dts", default="1,2.5,5,7.5,10,12",
                        help="steps [ms], comma separated (default 1,2.5,5,7.5,10,12)")
    parser.add_argument("--repeat", type=int, default=1,
                        help="timed runs per dt and engine, the fastest kept (default 1; more on a loaded machine)")
    parser.add_argument("--duration", type=float, default=6.0,
                        help="simulated time [s], a multiple of lcm(dts) (default 6: the arm motion, 2-6 s)")
    parser.add_argument("--ref-factor", type=int, default=4, help="reference step = min(dts) / K (default 4)")
    parser.add_argument("--unchecked", action="store_true",
                        help="run steps that swmr.simulate's step check refuses (the check switched off)")
    parser.add_argument("--no-limit-step", action="store_true",
                        help="do not add the largest step the step check admits (lcm(dts) / k) to the steps")
    parser.add_argument("--engines", default=",".join(ENGINES), help=f"comma separated, of {ENGINES}")
    parser.add_argument("--plot", default=os.path.join("results", "bench_work_precision.png"),
                        help="where to write the plot (default results/bench_work_precision.png; '' for none)")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON to PATH")
    args = parser.parse_args(argv)
    try:
        dts_ms = sorted(Fraction(s.strip()) for s in args.dts.split(","))
    except ValueError:
        parser.error(f"--dts must be numbers [ms] separated by commas, got {args.dts!r}")
    if not dts_ms or dts_ms[0] <= 0:
        parser.error(f"--dts must be > 0 [ms], got {args.dts!r}")
    engines = tuple(e.strip() for e in args.engines.split(","))
    bad = [e for e in engines if e not in ENGINES]
    if bad:
        parser.error(f"--engines: unknown {bad}, known {ENGINES}")
    if args.repeat < 1:
        parser.error(f"--repeat must be >= 1, got {args.repeat}")
    if args.ref_factor < 1:
        parser.error(f"--ref-factor must be >= 1, got {args.ref_factor}")
    out_ms = dts_ms[0]
    for d in dts_ms[1:]:  # lcm of the steps, as fractions of a millisecond
        out_ms = Fraction(math.lcm(out_ms.numerator * d.denominator, d.numerator * out_ms.denominator),
                          out_ms.denominator * d.denominator)
    n_out = Fraction(args.duration).limit_denominator(10**6) * 1000 / out_ms
    if n_out.denominator != 1 or n_out < 1:
        parser.error(f"--duration {args.duration:g} s must be a multiple of lcm(dts) = {float(out_ms):g} ms")
    ref_ms = dts_ms[0] / args.ref_factor
    base = Scenario.paper().replace(duration=args.duration, output_dt=float(out_ms) / 1e3)
    dt_admitted = largest_admitted_step(base.robot)
    if args.unchecked:
        swmr_simulate.check_step = lambda params, dt: None  # this process only: see --help
    robot = build_robot(base.robot)
    swmr_simulate.simulate(base.replace(duration=0.2, output_dt=0.2), robot=robot, engine="compiled")  # warm up

    t0 = time.perf_counter()
    refs = {}
    ref_sc = base.replace(dt=float(ref_ms) / 1e3)
    if any(e.startswith("swmr") for e in engines):
        refs["swmr"] = run("swmr python", ref_sc, robot)
    if "model C" in engines:
        refs["model C"] = run("model C", ref_sc, robot)
    for k, r in refs.items():
        if isinstance(r, str):
            raise SystemExit(f"the reference run of {k} at dt = {float(ref_ms):g} ms did not finish: {r}")
    ref_wall = time.perf_counter() - t0

    rows = []
    limit_ms = None  # the largest step on the output grid that the step check admits, if not among dts
    if math.isfinite(dt_admitted) and not args.no_limit_step:
        cand = out_ms / math.ceil(out_ms / Fraction(1e3 * dt_admitted).limit_denominator(10**6))
        if cand not in dts_ms and cand > dts_ms[0]:
            limit_ms = cand
            dts_ms = sorted([*dts_ms, cand])
    for d in dts_ms:  # the engines interleaved at each dt
        sc = base.replace(dt=float(d) / 1e3)
        for engine in engines:
            res = run(engine, sc, robot)
            row = {"engine": engine, "dt_ms": float(d), "limit_step": d == limit_ms}
            if isinstance(res, str):
                row["status"] = res
            else:
                pos, att = errors(res, refs["model C" if engine == "model C" else "swmr"])
                walls, cpus = [], []
                for _ in range(args.repeat):  # the steps alone, the fastest of --repeat
                    cpu_us, info = cpu_per_step(lambda s_, e=engine: run(e, s_, robot), sc)
                    walls.append(info["wall_time"])
                    cpus.append(cpu_us * info["steps"] * 1e-6)
                wall, cpu = min(walls), min(cpus)
                row.update(status="ok", ran=res.info["engine"], pos_err_m=pos, att_err_rad=att, wall_s=wall,
                           cpu_s=cpu, wall_with_samples_s=res.info["wall_time"], us_per_step=1e6 * wall / info["steps"],
                           real_time_factor=args.duration / wall, real_time_factor_cpu=args.duration / cpu)
            rows.append(row)

    print(f"paper manoeuvre, {args.duration:g} s, samples every {float(out_ms):g} ms; reference: the same model "
          f"at dt = {float(ref_ms):g} ms ({ref_wall:.1f} s wall for the references)"
          + ("; step check OFF (--unchecked)" if args.unchecked else ""))
    print(f"largest dt that swmr.simulate's step check admits for this robot: {1e3 * dt_admitted:.4g} ms")
    print(f"{'engine':<15}{'dt [ms]':>8}{'pos err [m]':>13}{'att err [rad]':>15}{'wall [s]':>10}{'us/step':>9}"
          f"{'RTF':>8}{'RTF cpu':>9}   ran")
    for r in rows:
        if r["status"] != "ok":
            print(f"{r['engine']:<15}{r['dt_ms']:>8.4g}   {r['status']}")
            continue
        print(f"{r['engine'] + (' *' if r['limit_step'] else ''):<15}{r['dt_ms']:>8.4g}{r['pos_err_m']:>13.2e}{r['att_err_rad']:>15.2e}{r['wall_s']:>10.3f}"
              f"{r['us_per_step']:>9.1f}{r['real_time_factor']:>8.1f}{r['real_time_factor_cpu']:>9.1f}   {r['ran']}")
    best = {}
    for engine in engines:
        ok = [r for r in rows if r["engine"] == engine and r["status"] == "ok"
              and r["pos_err_m"] <= TOL and r["att_err_rad"] <= TOL]
        best[engine] = max(ok, key=lambda r: r["dt_ms"]) if ok else None
    if limit_ms is not None:
        print(f"* dt = {float(limit_ms):.4g} ms = lcm(dts) / {round(out_ms / limit_ms)}: the largest step on the output "
              "grid that the step check admits (added; --no-limit-step leaves it out)")
    print(f"\nreal-time factor at the largest dt with errors <= {TOL:g} m / {TOL:g} rad (target >= 100, one core):")
    for engine, r in best.items():
        print(f"  {engine:<15}" + (f"{r['real_time_factor']:.1f} (wall), {r['real_time_factor_cpu']:.1f} (CPU time) "
                                   f"at dt = {r['dt_ms']:.4g} ms ({r['ran']})" if r else "none"))
    if "swmr" in refs and "model C" in refs:
        pos, att = errors(refs["model C"], refs["swmr"])
        print(f"model C's reference against swmr's (the two models' difference, not a step error): "
              f"{pos:.2e} m, {att:.2e} rad")

    if args.plot:
        plot(rows, engines, args.plot, args.duration)
        print(f"plot: {args.plot}")
    out = {"duration": args.duration, "output_dt_ms": float(out_ms), "ref_dt_ms": float(ref_ms),
           "largest_admitted_dt_ms": 1e3 * dt_admitted,
           "unchecked": args.unchecked, "rows": rows, "best": best}
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    return out


def largest_admitted_step(params, lo=1e-5, hi=0.1) -> float:
    """The largest dt [s] that :func:`swmr.simulate.check_step` admits for ``params`` (bisection to
    1e-9 relative; the check is monotone in dt), measured before ``--unchecked`` switches it off."""
    check = swmr_simulate.check_step

    def admitted(dt):
        try:
            check(params, dt)
        except StepTooLarge:
            return False
        return True

    if not admitted(lo):
        return math.nan
    if admitted(hi):
        return hi
    while hi - lo > 1e-9 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if admitted(mid) else (lo, mid)
    return lo


def plot(rows, engines, path: str, duration: float) -> None:
    """Error against wall time, log-log, one line per engine, position and attitude side by side."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for ax, key, label in ((axes[0], "pos_err_m", "base position error [m]"),
                           (axes[1], "att_err_rad", "attitude error [rad]")):
        for engine in engines:
            ok = [r for r in rows if r["engine"] == engine and r["status"] == "ok"]
            if not ok:
                continue
            x = [r["wall_s"] for r in ok]
            y = [max(r[key], 1e-16) for r in ok]
            ax.loglog(x, y, "o-", label=f"{engine} ({ok[0]['ran']})")
            for r, xi, yi in zip(ok, x, y):
                ax.annotate(f"{r['dt_ms']:.3g} ms", (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize=7)
        ax.axhline(TOL, color="grey", lw=0.8, ls="--")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel(f"wall time of the run [s] ({duration:g} s simulated)")
        ax.set_ylabel(label)
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("paper manoeuvre: work-precision (error against a converged reference)")
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
