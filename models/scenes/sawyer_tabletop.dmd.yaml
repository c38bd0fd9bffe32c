# Sawyer with its base welded at the world origin, in front of a table.
#
# World frame W = the robot base frame (`sawyer::base`, the frame the demonstrations record poses
# in): x forward, z up. The table top surface is at z = -0.285 and spans x 0.35..1.15,
# y -0.75..0.75 (the authors' pouring workcell). The robot's pedestal is deliberately not modelled:
# its real shape is not known here, and a guessed column under the base collided with the elbow in
# real pouring demonstrations. Task objects (receptacle, obstacles) belong in the domain scenes.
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
