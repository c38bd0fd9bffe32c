"""Poses and Jacobians of named frames over a plant's planning coordinates.

The planning state q is a selection of the plant's one-degree-of-freedom joints, in a given
order: the seven joints of one Sawyer, or two arms and a mobile base's prismatic joints (16).
:class:`FrameKinematics` owns a private plant context, writes q into it (other positions keep
their defaults), and evaluates frame poses and spatial Jacobians **with respect to q**
(the Jacobian's columns are the selected joints, in q's order). Poses and Jacobians may be
measured in any frame A of the plant (the world by default): the pose X_AF and the spatial
velocity [w_AF; v_AF] of F's origin measured and expressed in A, the row order of Drake's
``CalcJacobianSpatialVelocity``. A relative-pose constraint (a hand over a tray on a mobile
base) is then the same residual as an absolute one, evaluated in the tray's frame.

A call with the same q as the previous one reuses Drake's cached kinematics. Every q is
validated in Python first, because Drake answers some misuse (a wrong-size or NaN vector) with
``SystemExit``; the ``*_unchecked`` methods skip that validation for callers that validated q
once at their own boundary (a projection validates its start, and every iterate it makes is a
finite float array of the right size). Not thread-safe: give each thread its own instance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable

# A joint of the planning state: (model instance name, joint name).
JointRef = tuple[str, str]



def named_joint(plant: MultibodyPlant, instance_name: str, joint_name: str):
    """The plant's joint ``joint_name`` of model instance ``instance_name``; ValueError naming
    what is missing otherwise."""
    if not plant.HasModelInstanceNamed(instance_name):
        raise ValueError(f"no model instance named {instance_name!r} in the plant")
    instance = plant.GetModelInstanceByName(instance_name)
    if not plant.HasJointNamed(joint_name, instance):
        raise ValueError(f"model instance {instance_name!r} has no joint {joint_name!r}")
    return plant.GetJointByName(joint_name, instance)


class FrameKinematics:
    """Forward kinematics of any frame of a finalized plant over selected joints (see module).

    Attributes:
        joint_names: (nq,) "instance::joint" names, the order of q.
        lower: (nq,) lower position limits (joint units: rad or m).
        upper: (nq,) upper position limits.
    """

    def __init__(self, plant: MultibodyPlant, joints: Sequence[JointRef]):
        """Looks up the joints in ``plant`` and creates a private context.

        Args:
            plant: a finalized MultibodyPlant; the instance keeps a reference to it.
            joints: the planning coordinates, each (model instance name, joint name) of a
                one-degree-of-freedom joint, in the order of q.

        Raises:
            ValueError: plant not finalized, a name not found, a joint with other than one
                position, or a joint listed twice.
        """
        if not plant.is_finalized():
            raise ValueError("the plant must be finalized")
        if not joints:
            raise ValueError("the planning state needs at least one joint")
        q_index, v_index, lower, upper, names = [], [], [], [], []
        for instance_name, joint_name in joints:
            joint = named_joint(plant, instance_name, joint_name)
            if joint.num_positions() != 1 or joint.num_velocities() != 1:
                raise ValueError(f"joint {joint_name!r} is not a 1-DoF joint")
            q_index.append(joint.position_start())
            v_index.append(joint.velocity_start())
            lower.append(joint.position_lower_limits()[0])
            upper.append(joint.position_upper_limits()[0])
            names.append(f"{instance_name}::{joint_name}")
        if len(set(q_index)) != len(q_index):
            raise ValueError(f"a joint is listed twice in {list(joints)}")
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._frame_W = plant.world_frame()
        self._q_index = np.array(q_index, dtype=int)
        self._v_index = np.array(v_index, dtype=int)
        self._nq = len(q_index)
        # Fast path: the plant's whole position (velocity) vector is exactly q, in order.
        self._whole_q = (plant.num_positions() == self._nq
                         and np.array_equal(self._q_index, np.arange(self._nq)))
        self._whole_v = (plant.num_velocities() == self._nq
                         and np.array_equal(self._v_index, np.arange(self._nq)))
        self._q_plant = plant.GetPositions(self._context).copy()
        self._ones = np.ones(self._nq)
        self._zero = np.zeros(3)
        self._last_q_key = None  # bytes of the q last written into the context
        self._frames: dict[str, Frame] = {}
        self.joints = tuple((str(a), str(b)) for a, b in joints)
        self.joint_names = tuple(names)
        self.lower = np.array(lower, dtype=float)
        self.upper = np.array(upper, dtype=float)
        self.lower.flags.writeable = False
        self.upper.flags.writeable = False

    # ------------------------------------------------------------------ properties
    @property
    def plant(self) -> MultibodyPlant:
        return self._plant

    @property
    def num_joints(self) -> int:
        """nq, the size of the planning state."""
        return self._nq

    @property
    def position_indices(self) -> np.ndarray:
        """(nq,) indices of q's joints in the plant's position vector."""
        return self._q_index.copy()

    def frame(self, name: str | Frame) -> Frame:
        """A frame of the plant: a Frame, "world", or "instance::frame" (cached by name)."""
        if not isinstance(name, str):
            return name
        if name not in self._frames:
            plant = self._plant
            if name == "world":
                frame = plant.world_frame()
            else:
                instance_name, sep, frame_name = name.rpartition("::")
                if not sep:
                    raise ValueError(f"frame {name!r}: give it as 'instance::frame'")
                if not plant.HasModelInstanceNamed(instance_name):
                    raise ValueError(f"frame {name!r}: no model instance {instance_name!r}")
                instance = plant.GetModelInstanceByName(instance_name)
                if not plant.HasFrameNamed(frame_name, instance):
                    raise ValueError(f"model instance {instance_name!r} has no frame "
                                     f"{frame_name!r}")
                frame = plant.GetFrameByName(frame_name, instance)
            self._frames[name] = frame
        return self._frames[name]

    # ------------------------------------------------------------------ q handling
    def validate(self, q) -> np.ndarray:
        """Returns q as a float array of shape (nq,).

        Raises:
            ValueError: q is not nq numbers, or has a NaN or infinite entry.
        """
        try:
            q = np.asarray(q, dtype=float)
        except (TypeError, ValueError) as e:
            raise ValueError(f"q must be {self._nq} numbers: {e}") from None
        if q.shape != (self._nq,):
            raise ValueError(f"q must have shape ({self._nq},), got {q.shape}")
        # sum(q) is NaN/inf when an entry is (a dot product is cheaper than
        # isfinite().all()); confirm element-wise only then, so that a sum overflowing near
        # 1e308 does not reject finite values.
        if not math.isfinite(q.dot(self._ones)) and not np.isfinite(q).all():
            raise ValueError(f"q has a NaN or infinite value: {q}")
        return q

    def within_limits(self, q, *, tolerance: float = 0.0) -> bool:
        """True when lower - tolerance <= q <= upper + tolerance for every joint."""
        q = self.validate(q)
        return bool(np.all(q >= self.lower - tolerance) and np.all(q <= self.upper + tolerance))

    def full_positions(self, q) -> np.ndarray:
        """The plant's whole position vector for q (other positions at their defaults)."""
        q = self.validate(q)
        if self._whole_q:
            return q.copy()
        out = self._q_plant.copy()
        out[self._q_index] = q
        return out

    def _set(self, q) -> None:
        self._set_unchecked(self.validate(q))

    def _set_unchecked(self, q: np.ndarray) -> None:
        key = q.tobytes()
        if key == self._last_q_key:
            return  # same q as the previous call: Drake's cached kinematics are still valid
        if self._whole_q:
            self._plant.SetPositions(self._context, q)
        else:
            self._q_plant[self._q_index] = q
            self._plant.SetPositions(self._context, self._q_plant)
        self._last_q_key = key

    def _jacobian_now(self, frame_F: Frame, frame_A: Frame) -> np.ndarray:
        J = self._plant.CalcJacobianSpatialVelocity(
            self._context, JacobianWrtVariable.kV, frame_F, self._zero, frame_A, frame_A)
        return J if self._whole_v else J[:, self._v_index]

    # ------------------------------------------------------------------ frames
    def frame_pose(self, frame: str | Frame, q, *,
                   measured_in: str | Frame | None = None) -> RigidTransform:
        """Pose X_AF of ``frame`` F in ``measured_in`` A (the world when None) at q."""
        frame_F = self.frame(frame)
        frame_A = self._frame_W if measured_in is None else self.frame(measured_in)
        self._set(q)
        return self._plant.CalcRelativeTransform(self._context, frame_A, frame_F)

    def frame_jacobian(self, frame: str | Frame, q, *,
                       measured_in: str | Frame | None = None) -> np.ndarray:
        """(6, nq) spatial Jacobian of F's origin, measured and expressed in A.

        Rows 0-2 are w_AF, rows 3-5 v_AF (Drake's order); columns follow :attr:`joint_names`.
        """
        frame_F = self.frame(frame)
        frame_A = self._frame_W if measured_in is None else self.frame(measured_in)
        self._set(q)
        return self._jacobian_now(frame_F, frame_A)

    def frame_pose_and_jacobian(self, frame: str | Frame, q, *,
                                measured_in: str | Frame | None = None
                                ) -> tuple[RigidTransform, np.ndarray]:
        """:meth:`frame_pose` and :meth:`frame_jacobian` from one position update."""
        frame_F = self.frame(frame)
        frame_A = self._frame_W if measured_in is None else self.frame(measured_in)
        self._set(q)
        X_AF = self._plant.CalcRelativeTransform(self._context, frame_A, frame_F)
        return X_AF, self._jacobian_now(frame_F, frame_A)

    # ------------------------------------------------------------------ inner loops
    def pose_matrix_unchecked(self, frame_F: Frame, frame_A: Frame | None,
                              q: np.ndarray) -> np.ndarray:
        """(4, 4) homogeneous matrix of X_AF at q, for a q already validated by the caller.

        ``frame_F`` and ``frame_A`` are resolved Frames (``frame_A`` None: the world); ``q`` a
        finite float (nq,) array (see the module: Drake aborts on a wrong size). The same
        numbers as ``frame_pose(F, q, measured_in=A).GetAsMatrix4()``.
        """
        self._set_unchecked(q)
        return self._plant.CalcRelativeTransform(
            self._context, self._frame_W if frame_A is None else frame_A,
            frame_F).GetAsMatrix4()

    def pose_and_jacobian_unchecked(self, frame_F: Frame, frame_A: Frame | None,
                                    q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`pose_matrix_unchecked` and :meth:`jacobian_unchecked` from one position
        update (the batched projection's)."""
        self._set_unchecked(q)
        frame_A = self._frame_W if frame_A is None else frame_A
        return (self._plant.CalcRelativeTransform(self._context, frame_A,
                                                  frame_F).GetAsMatrix4(),
                self._jacobian_now(frame_F, frame_A))

    def jacobian_unchecked(self, frame_F: Frame, frame_A: Frame | None,
                           q: np.ndarray) -> np.ndarray:
        """:meth:`frame_jacobian` for resolved frames and a q already validated by the caller
        (as for :meth:`pose_matrix_unchecked`)."""
        self._set_unchecked(q)
        return self._jacobian_now(frame_F, self._frame_W if frame_A is None else frame_A)
