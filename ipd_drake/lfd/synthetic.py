"""What every domain's synthetic demonstrator shares: which demonstrations mislead.

A *misleading* demonstration takes the intersection that dooms a later segment (the planar
domain's bottom green line, the pouring domain's pour pose on the blocked side, the hand-over's
transfer spot behind the T-wall's crossbar): a choice a human can show but the planner cannot
use. The robustness studies (``ipd-drake study misleading``) vary the share of such
demonstrations in each keyframe model; this module fixes which ones they are, the same way in
every domain.
"""

from __future__ import annotations

import math


def misleading_count(num_demos: int, share: float) -> int:
    """How many of ``num_demos`` demonstrations mislead at ``share`` (rounded to nearest).

    Rounding to the nearest count makes the studies' shares 0, 0.33, 0.67 and 1 of three
    demonstrations exactly 0, 1, 2 and 3 of them.

    Raises:
        ValueError: share outside [0, 1] or num_demos < 0.
    """
    if num_demos < 0:
        raise ValueError(f"num_demos must be >= 0, got {num_demos}")
    if not (isinstance(share, (int, float)) and math.isfinite(share) and 0.0 <= share <= 1.0):
        raise ValueError(f"misleading_share must be in [0, 1], got {share!r}")
    return int(math.floor(share * num_demos + 0.5))


def misleading_flags(num_demos: int, share: float) -> list[bool]:
    """Per demonstration, whether it misleads: the first :func:`misleading_count` do.

    Each demonstration keeps its own random stream whether it misleads or not, so a misleading
    demonstration is the honest one with the one choice changed.
    """
    count = misleading_count(num_demos, share)
    return [k < count for k in range(num_demos)]
