"""The pouring workcell of the paper's Domain III: scene files, robot instances, start.

World frame W = the robot base frame (the scenes weld ``sawyer::base`` at the origin), x
forward, z up. ``models/scenes/pouring.dmd.yaml`` holds the Sawyer, the table, the receptacle,
the lower box and the cup welded in the hand (its axis along the hand's +x, its centre 0.10 m
out along the hand's +z); ``pouring_obstacle.dmd.yaml`` adds the narrow-gap collision object.
"""

from __future__ import annotations

import numpy as np

from ipd_drake.robots.held_objects import CUP_MODEL_INSTANCE
from ipd_drake.robots.sawyer import DEFAULT_MODEL_INSTANCE

#: The pouring scene without the optional obstacle.
POURING_SCENE_URL = "package://ipd_drake_models/scenes/pouring.dmd.yaml"
#: The pouring scene with the narrow-gap obstacle.
POURING_OBSTACLE_SCENE_URL = "package://ipd_drake_models/scenes/pouring_obstacle.dmd.yaml"
#: Model instances that move with the arm in the pouring scenes (the cup is welded to the hand).
ROBOT_MODEL_INSTANCES = (DEFAULT_MODEL_INSTANCE, CUP_MODEL_INSTANCE)
#: Start configuration of the pouring domain (rad), from the authors' setup.
POURING_START_Q = np.array([0.4523310546875, 0.8259462890625, -1.3458369140625, 0.3512138671875,
                            1.7002646484375, -0.7999306640625, -1.324783203125])
POURING_START_Q.flags.writeable = False


def scene_url(obstacle: bool) -> str:
    """The scene with (True) or without (False) the narrow-gap obstacle."""
    return POURING_OBSTACLE_SCENE_URL if obstacle else POURING_SCENE_URL
