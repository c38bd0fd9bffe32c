#!/usr/bin/env python3
"""Hand-over (Domain IV): IPD-Relaxation success with honest and with misleading demonstrations.

Fits each synthetic participant's keyframe model on demonstrations of which a share mislead
(:mod:`ipd_drake.domains.handover.synthetic`: the cup set down with the base in the pocket
behind the T-wall's stem) and plans Omega Optimization trials (biased sampling) as
``ipd-drake evaluate handover`` does, with the remedy off and (``--remedy``) on. It prints the
success rate with its 95 % interval per share and remedy condition, where the base was when the
plan entered transfer A, the remedy's retries and which part of the plan failed.

    python scripts/probe_handover_misleading.py                  # shares 0 and 1, 5 x 4 trials
    python scripts/probe_handover_misleading.py --remedy --shares 0 0.67 1
    python scripts/probe_handover_misleading.py --test           # share 1, one trial
"""

from __future__ import annotations

import argparse
import collections
import dataclasses

import numpy as np

from ipd_drake.domains.handover.experiment import (
    HandoverEvaluationConfig,
    HandoverTask,
    load_handover_participants,
)
from ipd_drake.domains.handover.problem import HandoverProblem
from ipd_drake.domains.handover.synthetic import HandoverDemonstrationSetup
from ipd_drake.evaluation.report import wilson_interval
from ipd_drake.evaluation.trials import TrialKey


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shares", type=float, nargs="+", default=[0.0, 1.0])
    parser.add_argument("--participants", type=int, default=5, help="synthetic participants")
    parser.add_argument("--trials", type=int, default=4, help="per participant and condition")
    parser.add_argument("--remedy", action="store_true",
                        help="also run every share with the remedy on")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--test", action="store_true", help="smoke mode")
    args = parser.parse_args()
    shares = [1.0] if args.test else args.shares
    participants, trials = (1, 1) if args.test else (args.participants, args.trials)
    remedies = [False, True] if args.remedy else [False]
    print(f"OO, biased sampling; {participants} synthetic participant(s) x {trials} trial(s) "
          f"per share, seed {args.seed}")
    print(f"{'share':>5} {'remedy':>6} {'trials':>6} {'success %':>9} {'95 % interval':>14} "
          f"{'pocket %':>8} {'retries':>7}  failures")
    problem_config = HandoverEvaluationConfig().problem
    problem = HandoverProblem(problem_config)
    setup = HandoverDemonstrationSetup(problem)
    for share in shares:
        config = HandoverEvaluationConfig(seed=args.seed, synthetic_participants=participants,
                                          synthetic_misleading_share=share)
        by_participant = load_handover_participants(config, setup=setup)
        for remedy in remedies:
            options = config.sequencing_options()
            options = dataclasses.replace(
                options, remedy=dataclasses.replace(options.remedy, enabled=remedy))
            task = HandoverTask(by_participant, options, base_seed=args.seed,
                                problem=config.problem, keyframes=config.keyframes)
            state = task.setup()
            successes, pocket, retries = [], [], []
            failures: collections.Counter = collections.Counter()
            for participant in by_participant:
                for t in range(trials):
                    key = TrialKey("handover", participant, "biased", "OO", "no", t)
                    row = task.run_trial(state, key)
                    successes.append(bool(row["success"]))
                    pocket.append(row["side_a_enter"] == "pocket")
                    retries.append(int(row["retries"]))
                    if not row["success"]:
                        # "segment 1 (1, 2): timeout after ..." -> "segment 1 (1, 2) timeout"
                        part, _, why = str(row["failure_reason"]).partition(":")
                        failures[f"{part} {why.split()[0] if why.split() else ''}".strip()] += 1
            low, high = wilson_interval(sum(successes), len(successes))
            summary = ", ".join(f"{n} x {why}" for why, n in failures.most_common()) or "-"
            print(f"{share:5.2f} {'on' if remedy else 'off':>6} {len(successes):6d} "
                  f"{100 * np.mean(successes):9.1f} {f'{100 * low:.0f}-{100 * high:.0f}':>14} "
                  f"{100 * np.mean(pocket):8.0f} {np.mean(retries):7.1f}  {summary}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
