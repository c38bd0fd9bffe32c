# The cup hand-over workcell of the paper's Domain IV (two Sawyers, a 2-DOF holonomic mobile
# base with a tray, two tables, a T-shaped wall). The paper published no scene: this layout was
# designed and measured for ipd_drake (the design decisions: ipd_drake/domains/handover/__init__.py).
#
# World frame W: on the floor (z = 0), z up, at the mobile base's joint origin. All numbers in m.
#   sawyer_1   base frame (top of its pedestal) at (-0.15, -1.10, 0.90), yaw +90 deg: it faces +y
#              (Sawyer +x = world +y). Pedestal feet (0.77 x 0.70 box) span x -0.50..0.20,
#              y -1.6075..-0.8375, z -0.013..0.297 (no floor is modelled).
#   sawyer_2   base frame at (0.80, 1.20, 0.90), yaw -90 deg: it faces -y. Feet span x 0.45..1.15,
#              y 0.9375..1.7075.
#   table_1    handover_table.sdf (0.80 x 0.60), top surface at z 0.615 (0.285 m below the Sawyer
#              base frames, as in the pouring scene), centre (0.70, -1.20): x 0.30..1.10,
#              y -1.50..-0.90. Arm 1 starts holding the cup over it.
#   table_2    centre (1.60, 1.30): x 1.20..2.00, y 1.00..1.60. Arm 2's goal is over it.
#   mobile_base root welded at the origin; base_x in [-1.25, 1.25], base_y in [-0.60, 0.70]
#              (= the world x, y of base_link); chassis 0.40 x 0.40, so the base body sweeps
#              x -1.45..1.45, y -0.80..0.90. Cup spot (stand top) 0.75 above the floor.
#   t_wall     0.80 m high, 0.06 thick, junction of the centrelines at (-0.40, -0.05):
#              crossbar x -0.75..1.60, y -0.08..-0.02; stem x -0.43..-0.37, y -0.83..-0.08 (its end
#              is 7.5 mm from sawyer_1's pedestal feet).
#
#          y ^                              [sawyer_2]   [ table 2 ]
#       0.70 +-----------------------------------------------+   base joint-limit box
#            | S                                   [  B  ]   |   S = base start (-1.00, 0.45)
#            |                                               |
#      -0.05 |      ======================================== | ==  crossbar (to x = 1.60)
#            |       ^passage      ||                        |
#            |    (x < -0.95)      ||      pocket            |   pocket: closed by the stem, the
#            |  [ A-start side ]  ||  [ A - pocket side ]    |   crossbar and the joint limits
#      -0.60 +-------------------- || -----------------------+   (x <= 1.25, y >= -0.60)
#          -1.25                  stem   [sawyer_1] [ table 1 ]           1.25 -> x
#
# Planning regions (base x, y; defined in code, not here): transfer A x -0.80..0.25,
# y -0.60..-0.45 (straddles the stem: of its collision-free part 27.6 % lies on the start side,
# 72.4 % in the pocket); transfer B x 0.55..1.05, y 0.40..0.70 (all on the start side).
#
# The cup is NOT part of this file: its holder changes at run time (sawyer_1 hand -> tray ->
# sawyer_2 hand). Append it with a second directives string, e.g. for a hand:
#   - add_model: {name: cup, file: package://ipd_drake_models/objects/cup.sdf}
#   - add_weld: {parent: sawyer_1::right_hand, child: cup::cup,
#                X_PC: {translation: [0, 0, 0.10], rotation: !Rpy {deg: [0, 90, 0]}}}
# (cup axis along the hand's +x, centre 0.10 m along the hand's +z, as in pouring.dmd.yaml), and
# for the tray: parent mobile_base::cup_spot, X_PC translation [0, 0, 0.066] (cup frame = its
# centre; bottom 6 mm above the stand). Count the cup as part of the robot in the collision
# checker: robot_model_instances = sawyer_1, mobile_base, sawyer_2, cup.
#
# Plant positions (16, measured): sawyer_1 right_j0..j6 = 0..6, mobile_base base_x = 7,
# base_y = 8, sawyer_2 right_j0..j6 = 9..15 (the order of the add_model directives below).
directives:
- add_model:
    name: sawyer_1
    file: package://ipd_drake_models/robots/sawyer/sawyer.urdf
- add_weld:
    parent: world
    child: sawyer_1::base
    X_PC:
      translation: [-0.15, -1.10, 0.90]
      rotation: !Rpy { deg: [0.0, 0.0, 90.0] }
- add_model:
    name: mobile_base
    file: package://ipd_drake_models/robots/mobile_base/mobile_base.urdf
- add_weld:
    parent: world
    child: mobile_base::base_footprint
- add_model:
    name: sawyer_2
    file: package://ipd_drake_models/robots/sawyer/sawyer.urdf
- add_weld:
    parent: world
    child: sawyer_2::base
    X_PC:
      translation: [0.80, 1.20, 0.90]
      rotation: !Rpy { deg: [0.0, 0.0, -90.0] }
- add_model:
    name: table_1
    file: package://ipd_drake_models/objects/handover_table.sdf
- add_weld:
    parent: world
    child: table_1::table_top
    X_PC:
      translation: [0.70, -1.20, 0.615]
- add_model:
    name: table_2
    file: package://ipd_drake_models/objects/handover_table.sdf
- add_weld:
    parent: world
    child: table_2::table_top
    X_PC:
      translation: [1.60, 1.30, 0.615]
- add_model:
    name: t_wall
    file: package://ipd_drake_models/objects/t_wall.sdf
- add_weld:
    parent: world
    child: t_wall::t_wall
    X_PC:
      translation: [-0.40, -0.05, 0.0]
