"""The gamepad mapping: edge-triggered buttons onto the session's and the driver's commands."""

from __future__ import annotations

import pytest

import ipd_drake.recording.gamepad as mut


def test_buttons_fire_once_per_press():
    values = [1.0, 0, 0, 0, 0, 0, 0, 0, 0, 1.0, 0, 0, 1.0]
    commands, pressed = mut.button_commands(values, frozenset(), constraint_ids=(1, 2, 3),
                                            driver_buttons={12: "up"})
    assert commands == ["toggle:1", "start_stop", "up"]
    again, _ = mut.button_commands(values, pressed, constraint_ids=(1, 2, 3),
                                   driver_buttons={12: "up"})
    assert again == []  # still held: nothing new


def test_face_buttons_follow_the_domain_ids():
    values = [0, 1.0, 1.0]
    commands, _ = mut.button_commands(values, frozenset(), constraint_ids=(7,),
                                      driver_buttons={})
    assert commands == []  # B and X have no constraint in a one-constraint domain
    commands, _ = mut.button_commands([1.0], frozenset(), constraint_ids=(7,),
                                      driver_buttons={})
    assert commands == ["toggle:7"]


def test_dead_zone_rescales():
    assert mut.dead_zone(0.1, 0.15) == 0.0
    assert mut.dead_zone(-1.0, 0.15) == -1.0
    assert mut.dead_zone(0.575, 0.15) == pytest.approx(0.5)
    assert mut.axis([0.3], 3, 0.15) == 0.0
