#!/usr/bin/env python3
"""Pouring (Domain III): IPD-Relaxation success with honest and with misleading demonstrations.

Fits each synthetic participant's keyframe model on demonstrations of which a share mislead
(:mod:`ipd_drake.domains.pouring.synthetic`: the hover with the cup turned about the vertical)
and plans Omega Optimization trials (biased sampling) with and without the narrow-gap obstacle,
as ``ipd-drake evaluate pouring`` does. It prints the success rate per share and obstacle
condition and which part of the plan failed.

    python scripts/probe_pouring_misleading.py                     # shares 0 and 1, 4 x 5 trials
    python scripts/probe_pouring_misleading.py --shares 0 0.33 0.67 1 --participants 2
    python scripts/probe_pouring_misleading.py --test              # share 1, one trial each
"""

from __future__ import annotations

import argparse
import collections

import numpy as np

from ipd_drake.domains.pouring.experiment import (
    PouringEvaluationConfig,
    PouringTask,
    load_pouring_participants,
)
from ipd_drake.evaluation.trials import TrialKey


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shares", type=float, nargs="+", default=[0.0, 1.0])
    parser.add_argument("--participants", type=int, default=4, help="synthetic participants")
    parser.add_argument("--trials", type=int, default=5, help="per participant and condition")
    parser.add_argument("--obstacles", nargs="+", default=["yes", "no"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--test", action="store_true", help="smoke mode")
    args = parser.parse_args()
    shares = [1.0] if args.test else args.shares
    participants, trials = (1, 1) if args.test else (args.participants, args.trials)
    print(f"OO, biased sampling; {participants} synthetic participant(s) x {trials} trial(s) "
          f"per share and obstacle condition, seed {args.seed}")
    print(f"{'share':>5} {'obstacle':>8} {'trials':>6} {'success %':>9}  failures")
    for share in shares:
        config = PouringEvaluationConfig(seed=args.seed, synthetic_participants=participants,
                                         synthetic_misleading_share=share)
        by_participant = load_pouring_participants(config)
        task = PouringTask(by_participant, config.sequencing_options(), base_seed=args.seed)
        state = task.setup()
        for obstacle in args.obstacles:
            successes, failures = [], collections.Counter()
            for participant in by_participant:
                for t in range(trials):
                    key = TrialKey("pouring", participant, "biased", "OO", obstacle, t)
                    row = task.run_trial(state, key)
                    successes.append(bool(row["success"]))
                    if not row["success"]:
                        # "segment 4 (1, 2): timeout after ..." -> "segment 4 (1, 2) timeout"
                        part, _, why = str(row["failure_reason"]).partition(":")
                        failures[f"{part} {why.split()[0] if why.split() else ''}".strip()] += 1
            summary = ", ".join(f"{n} x {why}" for why, n in failures.most_common()) or "-"
            print(f"{share:5.2f} {obstacle:>8} {len(successes):6d} "
                  f"{100 * np.mean(successes):9.1f}  {summary}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
