"""Sweep throughput: swmr.sweep.run on 1 and 2 local worker processes, and on Dask (issue 14).

Run: python benchmarks/bench_sweep.py [--runs 32] [--duration 60.0] [--repeat 1]

A grid sweep of ``--runs`` paper-manoeuvre runs (one parameter, the speed, 6-10 m/s; ``--duration``
simulated seconds each) into a fresh dataset each time, through

- ``local 1``: one after the other in this process (warmed up first: no start-up cost);
- ``local 2``: the default, a pool of 2 worker processes started inside the timing (forked from
  this warmed process, they inherit its loaded kernels; forked by ``swmr sweep``, each loads them,
  about 0.6 s, in parallel);
- ``dask 2 (warm)``: an existing ``distributed.LocalCluster`` of 2 worker processes (one thread
  each), given by ``scheduler=`` (started and warmed up before the timing);
- ``dask 2 (new)``: ``workers=2``, a LocalCluster started and closed inside the timing.

Prints the best wall time over ``--repeat`` interleaved rounds, runs per wall second, simulated
seconds per wall second (per worker), the speed-up over ``local 1`` (target for ``local 2``:
>= 1.8x on 2 cores), each mode's overhead per run against the local pool,
(wall - wall of local 2) / runs, and for the local modes the CPU time spent (this process and its
ended worker processes: the work of the runs plus each worker's start-up and first kernel load). Every timed sweep also writes its row files (Parquet), as a real
sweep does. A shared, loaded machine lowers every figure; compare the rows of one table.

Measured on this machine (2 cores shared with other jobs, best of 2-3 interleaved rounds):

- 32 runs of 60 s (the default): local 1 25.2 s, local 2 13.7 s (**1.84x**), Dask warm 14.1 s
  (+12 ms per run against the local pool), a new LocalCluster 16.7 s (+93 ms per run: its start);
  16 runs of 60 s gave 1.75x (the pool's start is spread over fewer runs).
- 40 runs of 0.2 s (the tests' job): local 1 0.88 s, local 2 0.54 s (1.62x), Dask warm 0.72 s
  (+4 ms per run), a new LocalCluster 2.97 s (+61 ms per run). Hence local processes by default.
"""

from __future__ import annotations

import argparse
import resource
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from swmr import sweep

PAPER = Path(__file__).resolve().parents[1] / "scenarios" / "paper.toml"


def spec(runs: int, duration: float) -> dict:
    speeds = [float(v) for v in np.round(np.linspace(6.0, 10.0, runs), 9)]
    return {"base": {"scenario": str(PAPER), "duration_s": duration},
            "parameter": [{"path": "speed", "values": speeds}]}


def cpu_seconds() -> float:
    """CPU time of this process and of its children that ended (the local pool's workers) [s]."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def timed(spec_dict: dict, folder: Path, **kwargs) -> tuple[float, float]:
    """Wall time and CPU time (here and in the ended children) of one sweep into a fresh dataset [s]."""
    out = Path(tempfile.mkdtemp(dir=folder)) / "ds"
    c0, t0 = cpu_seconds(), time.perf_counter()
    df = sweep.run(spec_dict, out=out, **kwargs)
    wall, cpu = time.perf_counter() - t0, cpu_seconds() - c0
    assert (df["status"] == "ok").all(), df[df["status"] != "ok"][["run_id", "message"]]
    shutil.rmtree(out.parent)
    return wall, cpu


def main() -> None:
    from distributed import LocalCluster

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=32)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    job = spec(args.runs, args.duration)
    folder = Path(tempfile.mkdtemp(prefix="bench_sweep-"))
    modes = ("local 1", "local 2", "dask 2 (warm)", "dask 2 (new)")
    best = dict.fromkeys(modes, (float("inf"), float("nan")))
    try:
        timed(spec(2, 0.05), folder, processes=1)  # load the kernels here once
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
            timed(spec(4, 0.05), folder, scheduler=cluster.scheduler_address)  # and on the cluster's workers
            for _ in range(args.repeat):  # interleaved: every mode sees the same load
                for mode in modes:
                    kwargs = {"local 1": {"processes": 1}, "local 2": {"processes": 2},
                              "dask 2 (warm)": {"scheduler": cluster.scheduler_address},
                              "dask 2 (new)": {"workers": 2}}[mode]
                    best[mode] = min(best[mode], timed(job, folder, **kwargs))  # (wall, cpu) of the best wall
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    sim = args.runs * args.duration
    print(f"sweep of {args.runs} paper runs of {args.duration:g} s, best of {args.repeat} interleaved rounds")
    print(f"{'mode':>14} {'wall [s]':>9} {'runs/s':>7} {'sim s/wall s':>13} {'per worker':>11} "
          f"{'speed-up':>9} {'overhead/run vs local 2 [ms]':>29} {'CPU [s]':>8}")
    wall2 = best["local 2"][0]
    for mode, (wall, cpu) in best.items():
        workers = 1 if mode == "local 1" else 2
        over = (wall - wall2) / args.runs * 1e3
        shown = f"{cpu:.2f}" if mode.startswith("local") else "n/a"  # Dask's workers are not our ended children
        print(f"{mode:>14} {wall:>9.2f} {args.runs / wall:>7.2f} {sim / wall:>13.2f} {sim / wall / workers:>11.2f} "
              f"{best['local 1'][0] / wall:>8.2f}x {over:>29.1f} {shown:>8}")
    print(f"speed-up of 2 local workers over 1: {best['local 1'][0] / wall2:.2f}x (target >= 1.8x)")


if __name__ == "__main__":
    main()
