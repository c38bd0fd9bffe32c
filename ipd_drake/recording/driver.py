"""What the recorder needs of a domain: the :class:`RecordingDriver` protocol.

A driver owns the robot's configuration q while a person records, and knows the domain: its
constraint ids and names, the keys that move the robot, how one tick of commands moves it (and
when a step must be refused: a wall, a collision, a joint limit), how to draw the scene and
the constraint regions in Meshcat, and whether the annotated constraints hold right now.

The session (:mod:`ipd_drake.recording.session`) does everything else: the tick loop, the
start / stop / save / discard keys, the constraint toggles (keys 1, 2, 3 ...), the files. It
hands the driver the commands of one tick in :meth:`RecordingDriver.apply` together with the
active constraint set, so a driver whose behaviour depends on the annotation (e.g. an object
that may change holder only inside a transfer constraint) needs nothing more.

Commands are plain strings. The session's own are ``start``, ``stop``, ``save``, ``discard``
and ``toggle:<id>``; every other command comes from the driver's :attr:`key_bindings` (or its
gamepad mapping) and is passed to :meth:`RecordingDriver.apply` unchanged.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
from pydrake.geometry import Meshcat


@dataclasses.dataclass(frozen=True)
class KeyBinding:
    """A button of the Meshcat GUI, optionally bound to a key.

    Attributes:
        label: the button's text in the GUI (unique within the panel).
        keycode: the JavaScript ``KeyboardEvent.code`` that clicks it ("KeyW", "ArrowLeft",
            "Digit1", "Enter"); "" for a button clicked with the mouse only, or a label row.
        command: the command one click gives ("" for a label row that does nothing).
    """

    label: str
    keycode: str
    command: str


@dataclasses.dataclass(frozen=True)
class StepResult:
    """The outcome of one tick of motion commands.

    Attributes:
        moved: the configuration changed.
        refused: why a step was refused (the robot stays where it was), e.g. "the world's
            edge" or "the cup would touch lower_box"; None when nothing was refused.
    """

    moved: bool = False
    refused: str | None = None


@runtime_checkable
class RecordingDriver(Protocol):
    """A domain's side of the recorder (see the module docstring).

    Attributes:
        domain: the domain name written into the demonstrations ("planar").
        configuration_names: (nq,) names of q's coordinates.
        constraint_names: constraint id -> a short name for the GUI ("red line c1"); the
            domain's ids, the only ones that may be annotated.
        default_rate_hz: the recording rate when the user gives none (Hz).
        key_bindings: the driver's buttons and keys (motion, and anything else it offers).
        gamepad_buttons: W3C standard-gamepad button index -> driver command, edge-triggered
            (e.g. the d-pad); the session maps the face, start and back buttons itself.

    Optional: a driver of several robots may have ``coordinate_groups`` (group name -> column
    indices of q, e.g. ``{"sawyer_1": [0, ..., 6], "mobile_base": [7, 8]}``), which the session
    writes into every demonstration.
    """

    domain: str
    configuration_names: tuple[str, ...]
    constraint_names: Mapping[int, str]
    default_rate_hz: float
    key_bindings: tuple[KeyBinding, ...]
    gamepad_buttons: Mapping[int, str]

    @property
    def q(self) -> np.ndarray:
        """The current configuration (nq,), in the domain's units."""
        ...

    def reset(self) -> np.ndarray:
        """Puts the robot back at the task's start (a new take); returns q."""
        ...

    def apply(self, commands: Sequence[str], *, motion: np.ndarray | None, dt_s: float,
              active: frozenset[int]) -> StepResult:
        """Moves the robot by one tick of commands.

        Args:
            commands: the driver commands of this tick, in arrival order (one per key press).
            motion: continuous motion from a gamepad for this tick (the driver's
                :meth:`gamepad_motion`), or None.
            dt_s: the tick's duration (1 / rate, s).
            active: the constraint ids annotated now.
        """
        ...

    def gamepad_motion(self, axes: Sequence[float], button_values: Sequence[float],
                       dt_s: float) -> np.ndarray | None:
        """Continuous motion for one tick from a gamepad's sticks (None when at rest)."""
        ...

    def kept(self, active: frozenset[int]) -> dict[int, bool]:
        """Per annotated id: does the robot satisfy that constraint now (the domain's
        demonstration-time definition and tolerance, as ``demos inspect`` judges)."""
        ...

    def draw(self, meshcat: Meshcat) -> None:
        """Draws the scene and the constraint regions once (paths under ``recorder/``)."""
        ...

    def show(self, meshcat: Meshcat, *, active: frozenset[int], refused: bool) -> None:
        """Updates the drawing: the robot's pose, the highlighted (active) constraint
        regions, a refusal flash. Called every tick: send only what changed."""
        ...

    def indicator_position(self) -> np.ndarray:
        """(3,) world position (m) of the recording light the session draws."""
        ...

    def status_text(self) -> str:
        """A short state line for the GUI (e.g. which robot is driven), or ""."""
        ...

    def metadata(self) -> dict[str, Any]:
        """The driver's settings, stored with every demonstration (JSON-serialisable)."""
        ...

    def close(self) -> None:
        """Releases what refers to the Meshcat (visualizers); the driver is unusable after."""
        ...
