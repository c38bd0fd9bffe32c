"""Domain I's registry entry (see :mod:`ipd_drake.domains`)."""

from __future__ import annotations

from ipd_drake.domains import DomainEntry


def _rules():
    from ipd_drake.domains.biased_sampling.scene import DOMAIN_NAME
    from ipd_drake.lfd.validation import DemonstrationRules
    from ipd_drake.robots import sawyer

    kinematics = sawyer.kinematics_alone()
    return DemonstrationRules(domain=DOMAIN_NAME, nq=7, configuration_names=sawyer.JOINT_NAMES,
                              constraint_ids=(), lower=tuple(float(v) for v in kinematics.lower),
                              upper=tuple(float(v) for v in kinematics.upper), annotated=False)


class UnannotatedArmDomain:
    """Domain I's demonstrations for inspection: task-agnostic poses, no constraint ids."""

    constraint_ids: tuple[int, ...] = ()

    def constraint_for_set(self, ids):
        from ipd_drake.manifolds.constraints import Unconstrained

        if ids:
            raise ValueError(f"the biased-sampling demonstrations carry no constraint ids: {ids}")
        return Unconstrained(7)


def _inspect_extras(demo) -> dict:
    from ipd_drake.robots.sawyer import recorded_pose_errors

    return recorded_pose_errors(demo)


def _register(groups: dict) -> None:
    from ipd_drake.domains.biased_sampling.cli import register

    register(groups)


ENTRY = DomainEntry(name="biased-sampling",
                    title="demonstration-biased sampling for projection (paper Domain I)",
                    published_format="cairo_sawyer", rules=_rules,
                    inspection_domain=UnannotatedArmDomain, inspect_extras=_inspect_extras,
                    register_commands=_register)
