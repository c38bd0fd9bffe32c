"""The pouring task end to end on synthetic demonstrations: one OO plan and its invariants."""

import dataclasses

import numpy as np
import pytest

from ipd_drake.domains.pouring_problem import PouringProblem, PouringProblemConfig
from ipd_drake.experiments import TrialKey
from ipd_drake.experiments_pouring import (
    POURING_COLUMNS,
    evaluate_pouring_plan,
    fit_pouring_model,
    pouring_goal,
    pouring_planner_options,
    run_pouring_trial,
)
from ipd_drake.sequencing import plan_ipd_relaxation
from ipd_drake.synthetic.pouring import generate_pouring_demonstrations


@pytest.fixture(scope="module")
def setup():
    problem = PouringProblem(PouringProblemConfig(obstacle=False))
    demos = generate_pouring_demonstrations(3, rng=np.random.default_rng(3))
    model = fit_pouring_model(demos, problem)
    problem.goal = pouring_goal(problem, demos, model)
    return problem, demos, model


def test_oo_plan_is_exact_at_the_ends_and_on_the_manifolds(setup):
    problem, _, model = setup
    options = dataclasses.replace(pouring_planner_options(), method="OO", sampling="biased")
    plan = plan_ipd_relaxation(problem, model, options=options, rng=np.random.default_rng(0))
    assert plan.success, plan.failure_reason
    assert np.array_equal(plan.path[0], problem.start)
    assert np.array_equal(plan.path[-1], problem.goal)
    assert all(problem.is_valid(q) for q in plan.path)
    for ip in plan.intersection_points:
        assert problem.constraints.satisfied(ip.constraint_ids, ip.q)
    row = evaluate_pouring_plan(plan, problem, reference=None)
    assert row["a2f"] >= 0.999
    assert row["path_length"] > 0 and row["path_length_task_m"] > 0


def test_trial_rows_are_reproducible(setup):
    problem, _, model = setup
    key = TrialKey("pouring", "synthetic_1", "uniform", "OO", "no", 0)
    kwargs = dict(base_seed=5, problem=problem, model=model, goal=problem.goal, reference=None,
                  options=pouring_planner_options())
    a = run_pouring_trial(key, **kwargs)
    b = run_pouring_trial(key, **kwargs)
    assert list(a) == POURING_COLUMNS
    for column in POURING_COLUMNS:
        if column != "planning_time_s":
            assert a[column] == b[column] or (a[column] != a[column] and b[column] != b[column])


def test_bad_goal_is_a_clear_error(setup):
    problem, _, _ = setup
    with pytest.raises(ValueError):
        PouringProblem(PouringProblemConfig(), goal=np.full(7, np.nan))
    with pytest.raises(ValueError):
        problem.goal_from_demonstrations(np.full((2, 6), 0.1), (2,))
