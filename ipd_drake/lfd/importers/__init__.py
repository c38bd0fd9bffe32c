"""Reading demonstrations: ipd_drake's own format and the formats the paper's authors published.

Published formats, by name (a domain says which one its recordings use):

* ``"cairo_2d_sim"``: the planar simulator's JSON ticks (:mod:`.planar`), converted to the
  planar world frame;
* ``"cairo_sawyer"``: the Sawyer recordings of the authors' simulator and robot
  (:mod:`.sawyer`), joint angles plus the recorded hand pose.

:func:`load_demonstration_file` reads one file in our own format (recognised by its ``"schema"``
key) or in the given published format; :func:`load_demonstrations` reads every file of a path
(see :func:`~.discovery.discover_participants`). Every problem in a file raises
:class:`~ipd_drake.lfd.demonstrations.DemonstrationFormatError` naming the file, the row and the
field.
"""

from __future__ import annotations

import dataclasses
import logging
import os
from collections.abc import Callable
from pathlib import Path

from ipd_drake.lfd.demonstrations import (
    SCHEMA_NAME,
    Demonstration,
    DemonstrationFormatError,
    demonstration_from_dict,
    read_json,
)
from ipd_drake.lfd.importers.discovery import (  # noqa: F401  (re-exported)
    DEMONSTRATION_SUFFIXES,
    PARTICIPANT_FOLDER_PREFIXES,
    discover_participants,
    is_demonstration_file,
    participant_from_folder,
)

_logger = logging.getLogger(__name__)

# A published-format reader: (parsed JSON, file, domain, participant) -> Demonstration.
Reader = Callable[[object, Path, str, str], Demonstration]


def _read_cairo_2d_sim(data, path: Path, domain: str, participant: str) -> Demonstration:
    from ipd_drake.lfd.importers.planar import planar_from_published_records

    return planar_from_published_records(data, file=path, participant=participant)


def _read_cairo_sawyer(data, path: Path, domain: str, participant: str) -> Demonstration:
    from ipd_drake.lfd.importers.sawyer import sawyer_from_published_records

    return sawyer_from_published_records(data, file=path, domain=domain,
                                         participant=participant)


#: Published formats by name.
PUBLISHED_FORMATS: dict[str, Reader] = {
    "cairo_2d_sim": _read_cairo_2d_sim,
    "cairo_sawyer": _read_cairo_sawyer,
}


def load_demonstration_file(path: str | os.PathLike, *, domain: str,
                            published_format: str | None = None,
                            participant: str | None = None, rules=None) -> Demonstration:
    """Reads one file (see :func:`_read_demonstration_file`) and, with ``rules`` (a domain's
    :class:`~ipd_drake.lfd.validation.DemonstrationRules`), checks it against them, naming
    this file in the message."""
    demo = _read_demonstration_file(path, domain=domain, published_format=published_format,
                                    participant=participant)
    if rules is not None:
        from ipd_drake.lfd.validation import check_demonstration

        check_demonstration(demo, rules, file=path)
    return demo


def _read_demonstration_file(path: str | os.PathLike, *, domain: str,
                             published_format: str | None = None,
                             participant: str | None = None) -> Demonstration:
    """Reads one file in our own format or in a published format.

    Our format is recognised by a ``"schema"`` key at the top level; its ``domain`` must match.
    The participant is ``participant`` when given, else (our format) the stored one when not
    empty, else the parent folder's name with a ``participant_`` prefix stripped.

    Args:
        path: the file (``.json`` or ``.json.gz``).
        domain: the domain the demonstration must belong to.
        published_format: a key of :data:`PUBLISHED_FORMATS` for files not in our format, or
            None when the domain has no published format.
        participant: overrides the participant.

    Raises:
        DemonstrationFormatError: the file is unreadable or malformed, for another domain, or
            in no format this domain reads.
        ValueError: unknown ``published_format``.
    """
    if published_format is not None and published_format not in PUBLISHED_FORMATS:
        raise ValueError(f"unknown published format {published_format!r}; known: "
                         f"{', '.join(PUBLISHED_FORMATS)}")
    path = Path(path)
    data = read_json(path)
    if isinstance(data, dict) and "schema" in data:
        demo = demonstration_from_dict(data, file=path)
        if demo.domain != domain:
            raise DemonstrationFormatError(
                path, f"the file is a {demo.domain!r} demonstration, expected {domain!r}",
                field="domain")
        if participant is None and not demo.participant:
            participant = participant_from_folder(path.resolve().parent)
        if participant is not None and participant != demo.participant:
            demo = dataclasses.replace(demo, participant=participant)
        _logger.debug(f"{path}: read {demo.num_ticks} ticks ({SCHEMA_NAME})")
        return demo
    if published_format is None:
        raise DemonstrationFormatError(
            path, f"not an ipd_drake demonstration (no 'schema' key), and the {domain!r} "
            f"domain has no published format")
    if participant is None:
        participant = participant_from_folder(path.resolve().parent)
    demo = PUBLISHED_FORMATS[published_format](data, path, domain, participant)
    _logger.debug(f"{path}: read {demo.num_ticks} ticks ({published_format})")
    return demo


def load_demonstrations(path: str | os.PathLike, *, domain: str,
                        published_format: str | None = None,
                        participant: str | None = None, rules=None) -> list[Demonstration]:
    """Reads every demonstration in a file or folder (see :func:`discover_participants`).

    All or nothing: if any file is bad, the error is raised and nothing is returned.

    Args:
        path: a demonstration file, a folder of them, or a folder of participant folders.
        domain, published_format: as for :func:`load_demonstration_file`.
        participant: overrides the participant of every demonstration (by default each file's
            folder gives it, with a ``participant_`` prefix stripped; our format's stored
            participant wins over the folder).
        rules: the domain's rules, checked file by file (see :func:`load_demonstration_file`).

    Returns:
        The demonstrations, participants in natural order, files sorted by name.

    Raises:
        DemonstrationFormatError: any malformed file (names file, row and field).
        FileNotFoundError: the path does not exist or holds no demonstration files.
    """
    groups = discover_participants(path)
    demos = [load_demonstration_file(file, domain=domain, published_format=published_format,
                                     participant=participant, rules=rules)
             for files in groups.values() for file in files]
    _logger.info(f"{path}: loaded {len(demos)} {domain} demonstration(s) of "
                 f"{len(groups)} participant(s)")
    return demos


def load_participants(path: str | os.PathLike, *, domain: str,
                      published_format: str | None = None,
                      rules=None) -> dict[str, list[Demonstration]]:
    """Demonstrations per participant of a folder (see :func:`discover_participants`).

    All or nothing, like :func:`load_demonstrations`; each participant's id is its folder's;
    ``rules`` as for :func:`load_demonstration_file`.
    """
    return {p: [load_demonstration_file(f, domain=domain, published_format=published_format,
                                        participant=p, rules=rules) for f in files]
            for p, files in discover_participants(path).items()}


def select_participants(found: dict[str, list[Demonstration]], participants,
                        *, source: str) -> dict[str, list[Demonstration]]:
    """The named participants of ``found`` (all of them when ``participants`` is empty).

    Raises:
        ValueError: a named participant is not in ``found`` (the message names ``source``).
    """
    if not participants:
        return dict(found)
    missing = [p for p in participants if p not in found]
    if missing:
        raise ValueError(f"{source}: no participant(s) {missing}; found {sorted(found)}")
    return {p: found[p] for p in participants}
