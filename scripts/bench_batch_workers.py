"""Trials per minute of the batch engine on the planar domain, with 1 and 2 (or K) workers.

Runs the same planar batch (built-in synthetic demonstrations, one participant) once per worker
count through :func:`ipd_drake.evaluation.batch.evaluate` (local worker processes, SQLite store in a
temporary folder) and prints, side by side: the wall time, the worker start-up (until the first
result), the steady-state rate (trials between the first and the last result) and the overall
rate. The speed-up is the ratio of the steady-state rates; start-up is paid once per run.

    python scripts/bench_batch_workers.py                  # 1 and 2 workers, 60 trials each
    python scripts/bench_batch_workers.py --workers 1 2 4 --trials 20
    python scripts/bench_batch_workers.py --repeat 3        # best of 3, interleaved
    python scripts/bench_batch_workers.py --test           # smoke mode (seconds)

The machine's load average is printed before and after: other processes on the cores skew it.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

from ipd_drake.domains.planar.experiment import (
    PlanarEvaluationConfig,
    build_task,
    load_planar_participants,
)
from ipd_drake.evaluation import batch


def bench(workers: int, *, task, keys) -> dict:
    """One run with ``workers`` processes; the times of its results."""
    times: list[float] = []

    def progress(p: batch.BatchProgress) -> None:
        if p.result is not None:
            times.append(time.perf_counter())

    with tempfile.TemporaryDirectory(prefix="bench_batch_") as out:
        t0 = time.perf_counter()
        result = batch.evaluate(task, keys, out_dir=out, workers=workers, progress=progress,
                                time_budget_s=600.0)
        wall = time.perf_counter() - t0
    n = len(times)
    steady = (n - 1) / (times[-1] - times[0]) * 60.0 if n > 1 and times[-1] > times[0] else 0.0
    return {"workers": workers, "trials": n, "wall_s": wall, "startup_s": times[0] - t0,
            "steady_per_min": steady, "overall_per_min": n / wall * 60.0,
            "success": result.counts["success"]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--trials", type=int, default=10,
                        help="trials per condition (10; 6 conditions)")
    parser.add_argument("--ip-method", nargs="+", default=["KF", "CO", "OO"])
    parser.add_argument("--sampling", nargs="+", default=["biased", "uniform"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=1, metavar="N",
                        help="run the worker counts N times, interleaved, and keep each "
                             "count's best run (less noise from other processes)")
    parser.add_argument("--test", action="store_true", help="smoke mode: a few trials")
    args = parser.parse_args(argv)
    if args.test:
        args.trials, args.ip_method, args.sampling = 2, ["KF"], ["biased"]
    config = PlanarEvaluationConfig(synthetic_participants=1, seed=args.seed,
                                    samplings=args.sampling, ip_methods=args.ip_method,
                                    trials=args.trials)
    task, keys = build_task(config, load_planar_participants(config))
    print(f"planar batch: {len(keys)} trials ({', '.join(args.sampling)} x "
          f"{', '.join(args.ip_method)} x {args.trials}), {os.cpu_count()} CPU(s), "
          f"load average before {os.getloadavg()[0]:.2f}")
    runs: dict[int, list[dict]] = {k: [] for k in args.workers}
    for _ in range(max(1, args.repeat)):
        for k in args.workers:
            runs[k].append(bench(k, task=task, keys=keys))
    rows = [max(runs[k], key=lambda r: r["steady_per_min"]) for k in args.workers]
    if args.repeat > 1:
        print(f"best of {args.repeat} interleaved runs per worker count")
    print(f"{'workers':>7} {'trials':>6} {'wall s':>7} {'start-up s':>10} "
          f"{'trials/min steady':>17} {'trials/min overall':>18}")
    for r in rows:
        print(f"{r['workers']:>7} {r['trials']:>6} {r['wall_s']:>7.1f} {r['startup_s']:>10.1f} "
              f"{r['steady_per_min']:>17.0f} {r['overall_per_min']:>18.0f}")
    base = rows[0]
    for r in rows[1:]:
        if base["steady_per_min"] > 0:
            print(f"speed-up {r['workers']} vs {base['workers']} worker(s): "
                  f"{r['steady_per_min'] / base['steady_per_min']:.2f}x steady, "
                  f"{r['overall_per_min'] / base['overall_per_min']:.2f}x overall")
    print(f"load average after {os.getloadavg()[0]:.2f}")
    ok = all(r["trials"] == len(keys) for rs in runs.values() for r in rs)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
