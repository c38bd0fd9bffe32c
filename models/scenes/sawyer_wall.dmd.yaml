# Sawyer holding a cup, in front of a table split by a wall: the "keep the cup upright while
# moving it to the other side of the wall" constrained planning problem.
#
# World frame W = the robot base frame (`sawyer::base`), x forward, z up, as in
# sawyer_tabletop.dmd.yaml: the table top surface is at z = -0.285 and spans x 0.35..1.15,
# y -0.75..0.75. The wall stands on the table along x at y = 0: x 0.45..1.15, y -0.02..0.02,
# z -0.285..0.015 (0.30 m high), so the table top is split into a right (y < 0) and a left (y > 0)
# region; the only ways across are over the wall or around its near end (x < 0.45, close to the
# robot).
#
# The cup (radius 0.04 m, height 0.12 m, frame at its centre, z along its axis) is welded to
# `sawyer::right_hand` in a side grasp: its axis along the hand's +x, its centre 0.10 m out along
# the hand's +z (where a gripper's fingers would hold it; no gripper is modelled). Same pose as
# ipd_drake.robots.primitives.CUP_IN_HAND (X_EC) and as the cup of pouring.dmd.yaml. The collision
# checker must count the cup as part of the robot: build it with
# model_instance_names=("sawyer", "cup") (ipd_drake.robots.primitives.WALL_SCENE_ROBOT_INSTANCES).
# Endpoints of the problem: ipd_drake.robots.primitives.WALL_START_Q / WALL_GOAL_Q.
directives:
- add_model:
    name: sawyer
    file: package://ipd_drake_models/robots/sawyer/sawyer.urdf
- add_weld:
    parent: world
    child: sawyer::base
- add_model:
    name: table
    file: package://ipd_drake_models/objects/table.sdf
- add_weld:
    parent: world
    child: table::table_top
    X_PC:
      translation: [0.75, 0.0, -0.285]
- add_model:
    name: wall
    file: package://ipd_drake_models/objects/wall.sdf
- add_weld:
    parent: world
    child: wall::wall
    X_PC:
      translation: [0.80, 0.0, -0.285]
- add_model:
    name: cup
    file: package://ipd_drake_models/objects/cup.sdf
- add_weld:
    parent: sawyer::right_hand
    child: cup::cup
    X_PC:
      translation: [0.0, 0.0, 0.10]
      rotation: !Rpy { deg: [0.0, 90.0, 0.0] }
