"""Options of IPD-Relaxation's remedy for misleading intersection points.

How the remedy works is in :mod:`ipd_drake.sequencing.ipd_relaxation`. This module does not use
``from __future__ import annotations``: the options are part of the evaluation configs, which are
loaded with ``yaml_load_typed``.
"""

import dataclasses

#: Which point of a failed segment the remedy redraws first.
REDRAW_FIRST = ("end", "start")


@dataclasses.dataclass
class RemedyOptions:
    """Retries of IPD-Relaxation after a failed segment (see the module docstring).

    Off by default, so that the paper's protocol (one attempt per trial) is unchanged.
    """

    # Whether a failed segment (or intersection) is retried from an earlier intersection point.
    enabled: bool = False
    # Which point of a failed segment is redrawn first: "end" (the point it ends at, the
    # newest choice: chronological backtracking) or "start" (the point it starts from); then,
    # after retries_per_point redraws, the one before it.
    redraw_first: str = "end"
    # Retries of one plan in total (count).
    max_retries: int = 8
    # Redraws of one intersection point before going back to the one before it (count).
    retries_per_point: int = 2
    # Radius of the excluded neighbourhood around a failed point, in the keyframe model's
    # feature units (planar: 0.5 = 50 px; an arm: 0.5 rad); the KDE bandwidth is 0.15.
    exclusion_radius: float = 0.5
    # Wall-clock budget of one plan with its retries (s), from the start of planning.
    time_budget_s: float = 120.0

    def validate(self) -> None:
        """Raises ValueError naming the first invalid field."""
        if self.redraw_first not in REDRAW_FIRST:
            raise ValueError(f"remedy.redraw_first must be one of {', '.join(REDRAW_FIRST)}, "
                             f"got {self.redraw_first!r}")
        for name in ("max_retries", "retries_per_point"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < (
                    0 if name == "max_retries" else 1):
                raise ValueError(f"remedy.{name} must be an integer >= "
                                 f"{0 if name == 'max_retries' else 1}, got {value!r}")
        for name in ("exclusion_radius", "time_budget_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    0 < value < float("inf")):
                raise ValueError(f"remedy.{name} must be a finite number > 0, got {value!r}")
