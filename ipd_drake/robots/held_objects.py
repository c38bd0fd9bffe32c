"""Objects a robot holds: the cup of the pouring, wall and hand-over scenes.

A held object is a model welded to a robot frame by a directive (:func:`held_cup_directives`,
built on :func:`~ipd_drake.robots.scenes.weld_directives`); list its model instance among the
collision checker's robot instances (see :mod:`ipd_drake.robots.scenes`).
"""

from __future__ import annotations

import math

from pydrake.math import RigidTransform, RotationMatrix

from ipd_drake.robots.scenes import weld_directives

#: The cup model: a cylinder, radius :data:`CUP_RADIUS`, height :data:`CUP_HEIGHT`, frame at
#: its centre with z along its axis (mouth toward +z).
CUP_URL = "package://ipd_drake_models/objects/cup.sdf"
#: Cup radius (m).
CUP_RADIUS = 0.04
#: Cup height (m).
CUP_HEIGHT = 0.12
#: Model instance name of the held cup in our scenes.
CUP_MODEL_INSTANCE = "cup"
#: The cup's body and frame name.
CUP_FRAME = "cup"
#: Pose X_EC of the cup frame C in the hand frame E (``right_hand``): a side grasp, the cup's
#: axis along the hand's +x (which points up in the pouring demonstrations, e.g. at
#: POURING_START_Q) and its centre 0.10 m out along the hand's +z (the approach axis, where a
#: gripper's fingers would hold it; no gripper is modelled).
CUP_IN_HAND = RigidTransform(RotationMatrix.MakeYRotation(math.pi / 2), [0.0, 0.0, 0.10])
#: The frame the held cup is welded to.
HAND_FRAME_SCOPED = "sawyer::right_hand"


def held_cup_directives(*, X_EC: RigidTransform = CUP_IN_HAND, name: str = CUP_MODEL_INSTANCE,
                        hand_frame: str = HAND_FRAME_SCOPED) -> str:
    """Directive items that weld the cup model to the hand (see :func:`weld_directives`).

    Append them to a scene's directives (``scene_text + held_cup_directives()``) and build the
    checker with ``model_instance_names=("sawyer", name)`` so the cup is part of the robot.

    Args:
        X_EC: pose of the cup frame in the hand frame; :data:`CUP_IN_HAND` by default.
        name: the cup's model instance name.
        hand_frame: the scoped frame to weld to.
    """
    return weld_directives(name=name, file=CUP_URL, parent=hand_frame, child=CUP_FRAME,
                           X_PC=X_EC)
