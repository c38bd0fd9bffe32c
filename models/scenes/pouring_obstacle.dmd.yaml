# The pouring workcell of the paper's Domain III WITH the optional collision object (the
# narrow-gap condition): a box 0.10 x 0.25 x 0.80 m at (0.65, -0.10, 0.80) (z 0.40..1.20),
# leaving a ~0.3 m vertical gap above the lower box (top z = 0.10) where the demonstrations
# pass. Everything else as in pouring.dmd.yaml.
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
- add_model:
    name: obstacle
    file: package://ipd_drake_models/objects/obstacle_box.sdf
- add_weld:
    parent: world
    child: obstacle::obstacle_box
    X_PC:
      translation: [0.65, -0.10, 0.80]
