# The paper's Domain I (biased sampling for projection): the Sawyer alone, its base 0.9 m above
# the world origin as in the authors' simulation, over the ground (top face at z = 0).
#
# World frame W: z up; the robot base frame B = W translated by (0, 0, 0.9). The Domain I TSRs
# are world poses of this scene (ipd_drake.domains.biased_sampling.scene); the recorded
# demonstration poses are in B. A point is compliant when it is collision-free here: no
# self-collision, no contact with the robot's head and pedestal, none with the ground.
directives:
- add_model:
    name: sawyer
    file: package://ipd_drake_models/robots/sawyer/sawyer.urdf
- add_weld:
    parent: world
    child: sawyer::base
    X_PC:
      translation: [0, 0, 0.9]
- add_model:
    name: ground
    file: package://ipd_drake_models/objects/ground.sdf
- add_weld:
    parent: world
    child: ground::ground
