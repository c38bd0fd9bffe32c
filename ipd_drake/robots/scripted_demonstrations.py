"""Scripted demonstrations: a frame driven through key poses by inverse kinematics.

A user with a new robot task and no recordings can still give IPD-Relaxation demonstrations: write
the task as a few key poses of a frame (the hand), each reached in a given time with the
constraint ids the demonstrator would annotate on the way, and :func:`scripted_demonstration`
turns them into a :class:`~ipd_drake.lfd.demonstrations.Demonstration` at a recording rate. Every
tick's target pose is interpolated (position linearly, orientation along the shortest rotation)
and reached by projecting the previous tick's configuration onto it (damped least squares inside
the joint limits, :func:`~ipd_drake.manifolds.pose.project_to_tsr`), so the joint path is
continuous from ``q_start``. Optional human-like imperfection: a smooth (Ornstein-Uhlenbeck)
drift of the recorded joints, and annotation toggles shifted early or late by a few ticks, drawn
from the ``rng`` passed in.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from pydrake.math import RigidTransform

from ipd_drake.lfd.demonstrations import Demonstration
from ipd_drake.lfd.imperfections import jitter_label_changes, ou_step
from ipd_drake.manifolds.pose import TsrConstraint, project_to_tsr
from ipd_drake.manifolds.projection import ProjectionOptions
from ipd_drake.manifolds.tsr import Tsr


@dataclasses.dataclass
class KeyPose:
    """One key pose of a scripted demonstration."""

    # The frame's target pose in the world.
    X_WF: RigidTransform
    # Time to move there from the previous pose (s).
    duration_s: float
    # The constraint ids annotated while moving there.
    constraint_ids: tuple[int, ...] = ()


def _slerp(X_a: RigidTransform, X_b: RigidTransform, s: float) -> RigidTransform:
    R_ab = X_a.rotation().inverse() @ X_b.rotation()
    axis_angle = R_ab.ToAngleAxis()
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RotationMatrix

    R = X_a.rotation() @ RotationMatrix(AngleAxis(s * axis_angle.angle(), axis_angle.axis()))
    p = (1.0 - s) * X_a.translation() + s * X_b.translation()
    return RigidTransform(R, p)


def scripted_demonstration(kinematics, *, q_start: np.ndarray, key_poses: Sequence[KeyPose],
                           domain: str, rng: np.random.Generator | None = None,
                           frame=None, rate_hz: float = 20.0, drift_rad: float = 0.0,
                           drift_correlation_s: float = 1.0, toggle_jitter_ticks: int = 0,
                           participant: str = "scripted",
                           tolerance: float = 1e-4) -> Demonstration:
    """A demonstration through ``key_poses`` (see the module docstring).

    Args:
        kinematics: the planning coordinates' kinematics (joint limits, frame poses).
        q_start: (nq,) the first configuration; the first key pose starts from its pose.
        key_poses: the poses to reach, in order.
        domain: the demonstration's domain name.
        rng: the source of the imperfections (None: none).
        frame: the driven frame; the kinematics' ``frame_E`` when None.
        rate_hz: recording rate (Hz).
        drift_rad: stationary std of the recorded joints' drift (rad; 0 = exact).
        drift_correlation_s: correlation time of the drift (s).
        toggle_jitter_ticks: annotation changes move by up to this many ticks either way.
        participant: the demonstration's participant.
        tolerance: inverse-kinematics tolerance per pose row (m / rad).

    Returns:
        The demonstration (times from 0 s at ``rate_hz``).

    Raises:
        ValueError: no key pose, a non-positive duration, or a pose the inverse kinematics
            cannot reach from the previous tick (the message names the key pose).
    """
    if not key_poses:
        raise ValueError("a scripted demonstration needs at least one key pose")
    frame = kinematics.frame_E if frame is None else kinematics.frame(frame)
    q = kinematics.validate(q_start).copy()
    X_prev = kinematics.frame_pose(frame, q)
    options = ProjectionOptions(tolerance_scale=1.0, max_iterations=60, max_step=0.5)
    dt = 1.0 / float(rate_hz)
    configurations, labels = [q.copy()], [tuple(key_poses[0].constraint_ids)]
    for k, key in enumerate(key_poses):
        if not key.duration_s > 0:
            raise ValueError(f"key pose {k}: duration_s must be positive, got {key.duration_s}")
        ticks = max(1, int(round(key.duration_s * rate_hz)))
        for t in range(1, ticks + 1):
            s = 0.5 - 0.5 * math.cos(math.pi * t / ticks)  # smooth start and stop
            target = Tsr(_slerp(X_prev, key.X_WF, s), None, np.zeros((6, 2)))
            constraint = TsrConstraint(kinematics, target, frame=frame,
                                       tolerance=(tolerance, tolerance))
            result = project_to_tsr(q, constraint, kinematics, options=options)
            if not result.success:
                raise ValueError(f"key pose {k}: inverse kinematics failed at tick {t} of "
                                 f"{ticks} ({result.reason})")
            q = result.q
            configurations.append(q.copy())
            labels.append(tuple(sorted(key.constraint_ids)))
        X_prev = key.X_WF
    Q = np.array(configurations)
    if rng is not None and drift_rad > 0:
        drift = np.zeros(Q.shape[1])
        for i in range(len(Q)):
            drift = ou_step(drift, rng.standard_normal(Q.shape[1]), dt=dt,
                            correlation=drift_correlation_s, std=drift_rad)
            Q[i] = np.clip(Q[i] + drift, kinematics.lower, kinematics.upper)
    if rng is not None and toggle_jitter_ticks > 0:
        labels = jitter_label_changes(labels, rng, toggle_jitter_ticks)
    return Demonstration(times=np.arange(len(Q)) * dt, configurations=Q,
                         active_constraints=tuple(labels), domain=domain,
                         participant=participant,
                         configuration_names=tuple(kinematics.joint_names),
                         metadata={"generator": f"{__name__}.scripted_demonstration",
                                   "key_poses": len(key_poses), "rate_hz": float(rate_hz)})
