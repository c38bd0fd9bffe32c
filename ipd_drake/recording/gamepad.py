"""A gamepad in the browser mapped onto the recorder's commands (a thin layer over the keys).

``Meshcat.GetGamepad()`` reports the first gamepad the page sees, in the W3C "standard" layout
(https://w3c.github.io/gamepad/#remapping): buttons 0 A (bottom), 1 B (right), 2 X (left), 3 Y
(top), 4/5 shoulder buttons, 6/7 triggers, 8 back, 9 start, 12-15 d-pad up, down, left, right;
axes 0/1 the left stick (x right, y **down**), 2/3 the right stick.

The session's own buttons: A, B, X toggle the domain's first three constraints (in id order),
Y saves, start starts or stops recording, back discards (twice, like Backspace). A driver adds
its own edge-triggered buttons (:attr:`~ipd_drake.recording.driver.RecordingDriver.
gamepad_buttons`, e.g. the d-pad for single steps) and reads the sticks for continuous motion
(:meth:`~ipd_drake.recording.driver.RecordingDriver.gamepad_motion`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

#: Standard-gamepad button index -> session command ("toggle:N" means the N-th constraint id).
SESSION_BUTTONS: dict[int, str] = {0: "toggle#0", 1: "toggle#1", 2: "toggle#2", 3: "save",
                                   8: "discard", 9: "start_stop"}
#: A button counts as pressed above this value (buttons report 0..1; triggers are analog).
PRESSED = 0.5


def pressed_buttons(button_values: Sequence[float]) -> frozenset[int]:
    """Indices of the buttons pressed now."""
    return frozenset(i for i, v in enumerate(button_values) if v > PRESSED)


def button_commands(button_values: Sequence[float], previous: frozenset[int], *,
                    constraint_ids: Sequence[int], driver_buttons: Mapping[int, str]
                    ) -> tuple[list[str], frozenset[int]]:
    """Commands of the buttons pressed since the previous poll (edge-triggered).

    Args:
        button_values: the gamepad's button values now.
        previous: :func:`pressed_buttons` of the previous poll.
        constraint_ids: the domain's constraint ids (A, B, X toggle the first three).
        driver_buttons: the driver's own button mapping.

    Returns:
        (commands in button order, the pressed set to pass as ``previous`` next time). The
        session command ``start_stop`` means start when not recording, stop when recording.
    """
    pressed = pressed_buttons(button_values)
    ids = sorted(constraint_ids)
    commands = []
    for i in sorted(pressed - previous):
        command = driver_buttons.get(i, SESSION_BUTTONS.get(i))
        if command is None:
            continue
        if command.startswith("toggle#"):
            k = int(command[len("toggle#"):])
            if k >= len(ids):
                continue
            command = f"toggle:{ids[k]}"
        commands.append(command)
    return commands, pressed


def dead_zone(value: float, width: float) -> float:
    """A stick axis with the band |value| < width set to 0 and the rest rescaled to 0..1."""
    if abs(value) < width:
        return 0.0
    sign = 1.0 if value > 0 else -1.0
    return sign * min(1.0, (abs(value) - width) / (1.0 - width))


def axis(axes: Sequence[float], index: int, width: float) -> float:
    """Axis ``index`` (0 when the gamepad has fewer) after :func:`dead_zone`."""
    return dead_zone(float(axes[index]), width) if index < len(axes) else 0.0
