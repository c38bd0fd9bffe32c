"""Robots in Drake: diagram and collision-checker builders, frame kinematics, planner callables.

* :mod:`~ipd_drake.robots.scenes`: RobotDiagram from model directives, a
  SceneGraphCollisionChecker over several model instances, weld directives for held objects.
* :mod:`~ipd_drake.robots.kinematics`: poses and Jacobians of frames over the plant's positions.
* :mod:`~ipd_drake.robots.sawyer`: the Sawyer's names, model and planner defaults.
* :mod:`~ipd_drake.robots.primitives`: the planner's callables (sample, distance, steer,
  project, validity) built from a checker and a constraint.

This is where Drake meets :mod:`ipd_drake.planning`, which knows no Drake.
"""
