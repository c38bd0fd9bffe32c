# The pouring workcell of the paper's Domain III, without the optional collision object.
#
# World frame W = the robot base frame (`sawyer::base`), x forward, z up. Geometry from the
# authors' scene (m; centres): table top surface z = -0.285 over x 0.35..1.15, y -0.75..0.75;
# receptacle cylinder r 0.12, h 0.10 at (0.78, -0.34, -0.28); lower box 0.25 x 0.25 x 0.60 at
# (0.80, -0.10, -0.20) (top at z = 0.10). The cup is held in the hand: its axis along the hand's
# +x (the world vertical at the reference "upright" hand orientation), its centre 0.10 m out
# along the hand's +z. Count the cup as part of the robot in the collision checker
# (model instances "sawyer" and "cup").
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
    name: receptacle
    file: package://ipd_drake_models/objects/receptacle.sdf
- add_weld:
    parent: world
    child: receptacle::receptacle
    X_PC:
      translation: [0.78, -0.34, -0.28]
- add_model:
    name: lower_box
    file: package://ipd_drake_models/objects/lower_box.sdf
- add_weld:
    parent: world
    child: lower_box::lower_box
    X_PC:
      translation: [0.80, -0.10, -0.20]
- add_model:
    name: cup
    file: package://ipd_drake_models/objects/cup.sdf
- add_weld:
    parent: sawyer::right_hand
    child: cup::cup
    X_PC:
      translation: [0.0, 0.0, 0.10]
      rotation: !Rpy { deg: [0.0, 90.0, 0.0] }
