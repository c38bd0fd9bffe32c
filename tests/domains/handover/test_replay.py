"""The hand-over replays' holders of the cup: from a recording's hand-over ticks, else from the
annotations (as the planner reads them)."""

from __future__ import annotations

import numpy as np

import ipd_drake.domains.handover.replay as mut
from ipd_drake.domains.handover.scene import ARM_1, ARM_2, CONFIGURATION_NAMES, ROUTE, TRAY
from ipd_drake.lfd.demonstrations import Demonstration

_SETS = ((1,),) * 3 + ((1, 2),) * 3 + ((1,),) * 3 + ((1, 3),) * 3 + ((1,),) * 3


def _demo(metadata=None) -> Demonstration:
    n = len(_SETS)
    return Demonstration(times=np.arange(n) / 20.0, configurations=np.tile(ROUTE["start"], (n, 1)),
                         active_constraints=_SETS, domain="handover",
                         configuration_names=CONFIGURATION_NAMES, metadata=metadata or {})


def test_holders_follow_the_annotations_without_a_recording():
    assert mut.demonstration_holders(_demo()) == [ARM_1] * 6 + [TRAY] * 6 + [ARM_2] * 3


def test_holders_follow_the_recorded_hand_overs():
    events = [{"sample": 4, "from": ARM_1, "to": TRAY}, {"sample": 10, "from": TRAY, "to": ARM_2}]
    demo = _demo({"recorder": {"driver": {"hand_overs": events}}})
    assert mut.demonstration_holders(demo) == [ARM_1] * 4 + [TRAY] * 6 + [ARM_2] * 5
