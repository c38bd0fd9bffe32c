# The "your own task" example (notebooks/your_own_task.ipynb): the Sawyer carries a cup upright
# from the left of the table, over a wall, into a shelf cubby on the right.
#
# World frame W = the robot base frame (`sawyer::base` at the origin), x forward, z up. The table
# top (table.sdf) is at z = -0.285 over x 0.35..1.15, y -0.75..0.75. The wall (wall.sdf, 0.70 m
# long along x, 0.04 m thick, 0.30 m high) stands on the table at y = 0, x 0.40..1.10, and
# reaches z = 0.015. The shelf cubby (shelf.sdf) stands on the table at x 0.66..0.93, y -0.61..-0.25;
# its interior floor is at z = 0.03 and its opening faces the robot (-x). The cup (cup.sdf) is
# welded in the hand as in the pouring scene: axis along the hand's +x, centre 0.10 m out along
# the hand's +z. The checker's robot is "sawyer" and "cup".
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
      translation: [0.75, 0.0, -0.285]
- add_model:
    name: shelf
    file: package://ipd_drake_models/objects/shelf.sdf
- add_weld:
    parent: world
    child: shelf::shelf
    X_PC:
      translation: [0.66, -0.43, 0.03]
- add_model:
    name: cup
    file: package://ipd_drake_models/objects/cup.sdf
- add_weld:
    parent: sawyer::right_hand
    child: cup::cup
    X_PC:
      translation: [0.0, 0.0, 0.10]
      rotation: !Rpy { deg: [0.0, 90.0, 0.0] }
