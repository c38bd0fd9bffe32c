"""How large one batch may be: a bound the commands check at parse time and the engine again.

Pure Python (no Drake, no numpy), so that building the command line's parser, which bounds
``replay --trial`` by it, loads nothing heavy.
"""

#: The most trials one batch may plan: its keys are held in memory and in the store's plan
#: (about 1 kB each); a larger study is split into batches (by participant or seed).
MAX_PLANNED_TRIALS = 1_000_000


def planned_trials(*, participants: int, samplings: int, ip_methods: int, trials: int,
                   obstacles: int = 1) -> int:
    """How many trials a batch plans (without building it)."""
    return participants * obstacles * samplings * ip_methods * trials
