"""Meshcat replay of a hand-over run: both arms, the base, the cup changing holder, regions.

The replay shows the workcell without the cup (``handover.dmd.yaml``) driven by the plan's 16
coordinates, and the cup as a Meshcat object of its own, posed at every waypoint by the
waypoint's holder (arm 1's hand, the tray, arm 2's hand): no single scene holds a cup that
changes hands. It also draws regions A and B on the floor (translucent green and blue), the
cup's path (black), the transition keyframes' cup positions (orange) and the intersection
points' (gold).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.geometry import Cylinder, Meshcat, Rgba
from pydrake.math import RigidTransform

from ipd_drake.robots.held_objects import CUP_HEIGHT, CUP_RADIUS
from ipd_drake.viz.meshcat import draw_box_region, draw_points, draw_polyline, publish_joint_path

#: Meshcat path of the replay's cup.
CUP_PATH = "handover/cup"
#: The replay's camera and the point it looks at (world, m).
CAMERA_IN_WORLD = np.array([-1.9, -2.4, 2.5])
CAMERA_TARGET = np.array([0.2, 0.0, 0.4])
# Height of the region boxes drawn on the floor (m).
_REGION_HEIGHT = 0.01


def _region(meshcat: Meshcat, path: str, region: Sequence[float], rgba: Rgba) -> None:
    x_lo, x_hi, y_lo, y_hi = (float(v) for v in region)
    draw_box_region(meshcat, path, size=(x_hi - x_lo, y_hi - y_lo, _REGION_HEIGHT),
                    X_WB=RigidTransform([(x_lo + x_hi) / 2, (y_lo + y_hi) / 2,
                                         _REGION_HEIGHT / 2]), rgba=rgba)


def show_handover_result(meshcat: Meshcat, *, scene: str, path: np.ndarray,
                         cup_poses: Sequence[RigidTransform], region_a: Sequence[float],
                         region_b: Sequence[float], keyframe_cup_points: np.ndarray | None = None,
                         intersection_cup_points: np.ndarray | None = None,
                         seconds_per_waypoint: float = 0.03) -> float:
    """Replays a hand-over trajectory with the cup on its holders and the regions drawn.

    Args:
        meshcat: the Meshcat to draw into.
        scene: the workcell's directives without the cup (``package://`` URL).
        path: (M, 16) the plan's waypoints (the plant's positions).
        cup_poses: M world poses of the cup, one per waypoint (from the waypoint's holder).
        region_a, region_b: the base regions [x_lo, x_hi, y_lo, y_hi] (m).
        keyframe_cup_points, intersection_cup_points: optional (K, 3) cup positions to mark.
        seconds_per_waypoint: replay time per waypoint (s).

    Returns:
        The replay's duration (s).
    """
    _region(meshcat, "constraints/region_A", region_a, Rgba(0.2, 0.8, 0.3, 0.35))
    _region(meshcat, "constraints/region_B", region_b, Rgba(0.2, 0.5, 1.0, 0.35))
    cup_points = np.array([X.translation() for X in cup_poses])
    draw_polyline(meshcat, "trajectory/cup", cup_points)
    if keyframe_cup_points is not None and len(keyframe_cup_points):
        draw_points(meshcat, "keyframes", keyframe_cup_points, radius=0.012)
    if intersection_cup_points is not None and len(intersection_cup_points):
        draw_points(meshcat, "intersection_points", intersection_cup_points, radius=0.02,
                    rgba=Rgba(1.0, 0.85, 0.0, 1.0))
    meshcat.SetObject(CUP_PATH, Cylinder(CUP_RADIUS, CUP_HEIGHT), Rgba(0.9, 0.9, 0.95, 1.0))
    meshcat.SetTransform(CUP_PATH, cup_poses[0])
    # From behind arm 1's corner, above: the T-wall, both regions and both arms in view.
    meshcat.SetCameraPose(camera_in_world=CAMERA_IN_WORLD, target_in_world=CAMERA_TARGET)
    return publish_joint_path(meshcat, path=path, scene=scene, model_instance=None,
                              seconds_per_waypoint=seconds_per_waypoint,
                              object_poses={CUP_PATH: list(cup_poses)})


def show_handover_run(meshcat: Meshcat, run) -> float:
    """Replays a :class:`~ipd_drake.domains.handover.experiment.HandoverDemoRun` (its plan must
    have succeeded) with its regions, keyframes and intersection points."""
    from ipd_drake.domains.handover.problem import holders_along
    from ipd_drake.domains.handover.scene import HANDOVER_SCENE_URL

    problem, plan = run.problem, run.plan
    holders = holders_along(plan.constraint_sequence)
    poses = [problem.cup_pose(q, holders[i]) for q, i in zip(plan.path, plan.segment_of_waypoint,
                                                             strict=True)]
    keyframes = [problem.cup_pose(q, holders[t.index]).translation()
                 for t in run.model.transitions for q in t.samples]
    points = [problem.cup_pose(p.q, holders[k]).translation()
              for k, p in enumerate(plan.intersection_points)]
    c = problem.config.constraints
    return show_handover_result(
        meshcat, scene=HANDOVER_SCENE_URL, path=plan.path, cup_poses=poses,
        region_a=c.region_a_m, region_b=c.region_b_m,
        keyframe_cup_points=np.array(keyframes), intersection_cup_points=np.array(points))
