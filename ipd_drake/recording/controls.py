"""The recorder's Meshcat GUI: key buttons, and rows whose labels show the recorder's state.

Facts this is built on (measured with Drake 1.51 and Chromium; see the README's recorder
section):

* A button with a key code is clicked by every ``keydown`` of that key in the page, auto-repeats
  of a held key included; Meshcat sends no key-up. So a key press is one command, and a held
  key gives a stream of them.
* Clicks are counted by the server (``GetButtonClicks``) and summed over every connected tab.
* A label cannot be changed in place: the row is deleted and added again, which resets its count
  and moves it to the end of the list. A click on the old row that reaches the server after the
  deletion is lost (the browser names the button it clicked).

Hence the panel keeps two blocks: **fixed** buttons (record control, motion keys), added once and
never touched, whose counts are never reset; then **rows** (constraint toggles whose label shows
ON/off, the status line, messages) replaced from the first changed row downwards. Before a keyed
row is replaced, its pending clicks are read, so nothing that reached the server is lost.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

from pydrake.geometry import Meshcat

from ipd_drake.recording.driver import KeyBinding

_logger = logging.getLogger(__name__)


class ControlPanel:
    """Buttons of one recorder in one Meshcat (use it from the Meshcat's thread only)."""

    def __init__(self, meshcat: Meshcat, fixed: Sequence[KeyBinding]):
        """Adds the fixed buttons.

        Raises:
            ValueError: two buttons share a label or a key code.
        """
        labels = [b.label for b in fixed]
        keys = [b.keycode for b in fixed if b.keycode]
        if len(set(labels)) != len(labels):
            raise ValueError(f"duplicate button labels in {labels}")
        if len(set(keys)) != len(keys):
            raise ValueError(f"two buttons share a key code in {keys}")
        self._meshcat = meshcat
        self._fixed = tuple(fixed)
        self._rows: list[KeyBinding] = []
        self._counts: dict[str, int] = {}
        for b in self._fixed:
            meshcat.AddButton(b.label, b.keycode)
            self._counts[b.label] = 0

    @property
    def labels(self) -> list[str]:
        """Every label, in the order the GUI lists them."""
        return [b.label for b in self._fixed] + [r.label for r in self._rows]

    def _clicks(self, buttons: Sequence[KeyBinding]) -> list[str]:
        commands = []
        for b in buttons:
            if not b.command:
                continue
            n = self._meshcat.GetButtonClicks(b.label)
            new = n - self._counts.get(b.label, 0)
            self._counts[b.label] = n
            commands += [b.command] * max(0, new)
        return commands

    def read(self) -> list[str]:
        """Commands clicked since the last read: fixed buttons first, then rows, each as many
        times as it was clicked."""
        return self._clicks(self._fixed) + self._clicks(self._rows)

    def set_rows(self, rows: Sequence[KeyBinding]) -> list[str]:
        """Replaces the rows below the fixed buttons, from the first one that differs.

        Returns:
            The commands of clicks on replaced keyed rows that arrived since the last
            :meth:`read` (process them as this tick's input).

        Raises:
            ValueError: a row's label or key code collides with another button.
        """
        rows = list(rows)
        labels = [b.label for b in self._fixed] + [r.label for r in rows]
        keys = [b.keycode for b in (*self._fixed, *rows) if b.keycode]
        if len(set(labels)) != len(labels) or len(set(keys)) != len(keys):
            raise ValueError(f"rows collide with other buttons: {[r.label for r in rows]}")
        first = 0
        while (first < len(rows) and first < len(self._rows)
               and rows[first] == self._rows[first]):
            first += 1
        if first == len(rows) == len(self._rows):
            return []
        replaced = self._rows[first:]
        pending = self._clicks(replaced)
        for r in replaced:
            self._meshcat.DeleteButton(r.label, strict=False)
            self._counts.pop(r.label, None)
        for r in rows[first:]:
            self._meshcat.AddButton(r.label, r.keycode)
            self._counts[r.label] = 0
        self._rows = rows
        return pending

    def close(self) -> None:
        """Deletes every button this panel added."""
        for b in (*self._fixed, *self._rows):
            self._meshcat.DeleteButton(b.label, strict=False)
        self._rows = []
        self._counts.clear()
