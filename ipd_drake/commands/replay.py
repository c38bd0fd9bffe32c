"""``ipd-drake replay DIR --trial N | --failed``: a trial stored by ``evaluate --save-paths``,
shown in Meshcat and written as a static HTML page.

``N`` is the trial's row in ``DIR/trials.csv`` counted from 1 (the first row under the header);
``--failed`` shows the first failed trial and lists the others' numbers. The domain's registry
entry (:mod:`ipd_drake.domains.registry`, its ``show_trial`` hook) draws the scene and animates
the trial: in real time from its timed trajectory, or its planned waypoints at a constant rate
when it was not timed; a failed trial's partial plan with the failing segment in red.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from pathlib import Path

from ipd_drake.commands.common import add_command, port_number, positive_int_at_most, say
from ipd_drake.commands.hooks import DomainEntry
from ipd_drake.evaluation.bounds import MAX_PLANNED_TRIALS


def show_stored_trial(meshcat, stored, entries: Mapping[str, DomainEntry]) -> float:
    """Draws and animates a :class:`~ipd_drake.evaluation.paths.StoredTrial` in ``meshcat``
    through its domain's registry entry (of ``entries``); returns the replay's duration (s).

    Raises:
        ValueError: the trial's domain is unknown or has no trial replay.
    """
    domain = str(stored.row.get("domain"))
    if domain not in entries:
        raise ValueError(f"trial {stored.number} is of an unknown domain {domain!r}")
    entry = entries[domain]
    if entry.show_trial is None:
        raise ValueError(f"the {domain} domain has no trial replay")
    return float(entry.show_trial(meshcat, stored))


def replay_stored_trial(directory, entries: Mapping[str, DomainEntry], *,
                        trial: int | None = None, failed: bool = False, out=None,
                        port: int | None = None, serve: bool = False) -> int:
    """Shows one stored trial in Meshcat, writes it as static HTML, prints what it shows.

    Args:
        directory: an ``evaluate --save-paths`` output folder.
        entries: the domains' registry entries by name.
        trial: the trial's row in trials.csv, from 1 (or ``failed``).
        failed: the first failed trial.
        out: the page to write (default ``DIR/replay_trial_N.html``).
        port: Meshcat's port (None: the first free one from 7000).
        serve: also serve the replay live on localhost until Ctrl-C.

    Returns:
        The exit code (0).

    Raises:
        FileNotFoundError, ValueError: no store, no such trial, no stored path, a domain
            without trial replays (each one line for the command line).
    """
    from ipd_drake.evaluation import paths
    from ipd_drake.viz.meshcat import export_static_html, make_meshcat, serve_until_interrupted

    directory = Path(directory)
    if not directory.is_dir():
        raise FileNotFoundError(f"{directory}: no such folder (give an evaluate --out folder)")
    rows = paths.stored_rows(directory)
    flag = "--trial"
    if failed:
        numbers = paths.failed_numbers(rows)
        if not numbers:
            raise ValueError(f"--failed: {directory} holds no failed trial (all {len(rows)} "
                             "succeeded); give --trial N")
        trial, flag = numbers[0], "--failed"
        others = numbers[1:]
        say(f"failed trials: {len(numbers)} of {len(rows)}; showing {trial}"
              + (f" (the others: --trial {', '.join(map(str, others[:20]))}"
                 + (", ..." if len(others) > 20 else "") + ")" if others else ""))
    stored = paths.load_stored_trial(directory, int(trial), rows=rows, flag=flag)
    out = Path(out) if out else directory / f"replay_trial_{stored.number}.html"
    meshcat = make_meshcat(port)
    duration = show_stored_trial(meshcat, stored, entries)
    html = export_static_html(meshcat, out)
    say(stored.title())
    record = stored.path
    for s in record.segments:
        if s.status == paths.PLANNED:
            say(f"  segment {s.index} {tuple(s.constraint_set)}: planned, {len(s.path)} "
                  "waypoints")
        else:
            reason = s.reason.split(": ", 1)[1] if paths.failed_part(s.reason) else s.reason
            say(f"  segment {s.index} {tuple(s.constraint_set)}: FAILED ({reason}); drawn in "
                  "red between its end points")
    if record.failed_intersection is not None:
        say(f"  intersection {record.failed_intersection}: no valid point (the segments "
              "after it were not planned)")
    how = ("real time from its timed trajectory" if stored.trajectory is not None else
           "its planned waypoints at a constant rate (not timed)")
    say(f"replay: {html} ({duration:.1f} s, {how}; opens in a browser without a server, "
          "play it under Animation)")
    if serve:
        say(f"Meshcat: {meshcat.web_url()} (localhost only); Ctrl-C to stop", flush=True)
        serve_until_interrupted(meshcat)
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    """``replay DIR --trial N | --failed``."""
    return replay_stored_trial(args.directory, args.entries, trial=args.trial,
                               failed=args.failed, out=args.out, port=args.port,
                               serve=args.meshcat)


def register(groups: dict, entries: Mapping[str, DomainEntry]) -> None:
    """Adds ``replay DIR``."""
    p = add_command(groups[""], "replay", cmd_replay,
                    "show a trial stored by 'evaluate --save-paths' in Meshcat (its timed "
                    "trajectory in real time; a failed trial's partial plan with the failing "
                    "segment in red) and write it as a static HTML page")
    p.set_defaults(entries=entries)
    p.add_argument("directory", metavar="DIR", help="an 'evaluate ... --save-paths' --out folder")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--trial", type=positive_int_at_most(MAX_PLANNED_TRIALS), metavar="N",
                       help="the trial's row in DIR/trials.csv, counted from 1 (the first row "
                            "under the header)")
    which.add_argument("--failed", action="store_true",
                       help="the first failed trial (the others' numbers are listed)")
    p.add_argument("--out", metavar="FILE.html",
                   help="the page to write (default: DIR/replay_trial_N.html)")
    p.add_argument("--meshcat", action="store_true",
                   help="also serve the replay live on localhost until Ctrl-C")
    p.add_argument("--port", type=port_number, default=None,
                   help="Meshcat's port (default: the first free one from 7000)")
