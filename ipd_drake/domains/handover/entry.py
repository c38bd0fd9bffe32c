"""The hand-over domain's registry entry (see :mod:`ipd_drake.domains`).

No demonstration of Domain IV was ever published, so there is no published format: the domain
reads our own JSON format only (with the optional ``coordinate_groups``).
"""

from __future__ import annotations

import functools

from ipd_drake.domains import DomainEntry


@functools.cache
def _scene() -> tuple:
    """(diagram, FrameKinematics over the 16 coordinates) of the workcell without the cup,
    one per process (the diagram keeps the plant alive)."""
    from ipd_drake.domains.handover.scene import HANDOVER_SCENE_URL, JOINTS
    from ipd_drake.robots.kinematics import FrameKinematics
    from ipd_drake.robots.scenes import build_robot_diagram

    robot = build_robot_diagram(scene=HANDOVER_SCENE_URL)
    return robot, FrameKinematics(robot.plant(), JOINTS)


def _kinematics():
    return _scene()[1]


def demonstration_rules():
    """What a hand-over demonstration must be: 16 coordinates within the position limits
    (+-0.1), constraint ids 1-3, at least one annotated tick."""
    from ipd_drake.domains.handover.constraints import CONSTRAINT_IDS, DOMAIN_NAME
    from ipd_drake.domains.handover.scene import CONFIGURATION_NAMES, NQ
    from ipd_drake.lfd.validation import DemonstrationRules

    kinematics = _kinematics()
    return DemonstrationRules(domain=DOMAIN_NAME, nq=NQ, configuration_names=CONFIGURATION_NAMES,
                              constraint_ids=CONSTRAINT_IDS,
                              lower=tuple(float(v) for v in kinematics.lower),
                              upper=tuple(float(v) for v in kinematics.upper))


class HandoverInspection:
    """The constraints ``demos inspect`` judges a hand-over demonstration by.

    The upright constraint depends on who holds the cup, which the sequence of sets says
    (:func:`~ipd_drake.domains.handover.problem.holders_along`): inspection asks for each run's
    constraint with :meth:`constraint_for_segment`.
    """

    def __init__(self):
        from ipd_drake.domains.handover.constraints import CONSTRAINT_IDS, HandoverConstraints

        self.constraint_ids = CONSTRAINT_IDS
        self.constraints = HandoverConstraints(_kinematics())

    def constraint_for_segment(self, sequence, index: int):
        from ipd_drake.domains.handover.problem import holders_along

        holder = holders_along([tuple(s) for s in sequence])[index]
        return self.constraints.constraint(sequence[index], (holder,))

    def constraint_for_set(self, ids):
        """The set's constraint with arm 1 holding the cup (the start of the task)."""
        from ipd_drake.domains.handover.scene import ARM_1

        return self.constraints.constraint(ids, (ARM_1,))


def _inspect_extras(demo) -> dict:
    """The demonstration's coordinate groups and the base's side of the stem at transfer A."""
    groups = {k: list(v) for k, v in demo.coordinate_groups.items()}
    out: dict = {"coordinate_groups": groups}
    runs = demo.constraint_runs()
    for ids, first, _ in runs:
        if 2 in ids:
            from ipd_drake.domains.handover.experiment import side_of_stem

            out["base_side_at_transfer_a"] = side_of_stem(demo.configurations[first])
            break
    return out


def _register(groups: dict) -> None:
    from ipd_drake.domains.handover.cli import register

    register(groups)


def _report_spec():
    from ipd_drake.domains.handover.experiment import REPORT_SPEC

    return REPORT_SPEC


ENTRY = DomainEntry(name="handover",
                    title="cup hand-over: two Sawyers and a mobile base (paper Domain IV)",
                    published_format=None, rules=demonstration_rules,
                    inspection_domain=HandoverInspection, inspect_extras=_inspect_extras,
                    register_commands=_register, report_spec=_report_spec)
