"""The Rethink Sawyer arm: building its plant from model directives, and fast kinematics.

The model is ``package://ipd_drake_models/robots/sawyer/sawyer.urdf`` (see that file for frames,
geometry and provenance). The planning state is the seven arm joints ``right_j0..right_j6`` (rad);
the end-effector frame E is ``right_hand``, the frame the demonstrations record and the
constraints refer to. Scenes weld the robot's ``base`` frame with a directive; in
``sawyer_tabletop.dmd.yaml`` it sits at the world origin, so W coincides with the recordings'
base frame B there.

:class:`SawyerKinematics` owns a dedicated plant context and computes X_WE(q) and the spatial
Jacobian of E in a few microseconds. It validates every q in Python first, because Drake
answers some misuse (a wrong-size or NaN vector) with ``SystemExit`` rather than an exception.
"""

from __future__ import annotations

import logging
import math
import os
import textwrap

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import (
    LoadModelDirectives,
    LoadModelDirectivesFromString,
    ProcessModelDirectives,
)
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.planning import RobotDiagram, RobotDiagramBuilder, SceneGraphCollisionChecker

from ipd_drake import resources

_logger = logging.getLogger(__name__)

#: The Sawyer model file.
SAWYER_URL = "package://ipd_drake_models/robots/sawyer/sawyer.urdf"
#: Sawyer welded at the world origin in front of a table.
TABLETOP_SCENE_URL = "package://ipd_drake_models/scenes/sawyer_tabletop.dmd.yaml"


def sawyer_alone_directives(base_height_m: float = 0.0) -> str:
    """Directives for the robot alone (model instance "sawyer"), base welded at (0, 0, z)."""
    weld = (f"""
        X_PC:
          translation: [0, 0, {float(base_height_m)!r}]""" if base_height_m else "")
    return textwrap.dedent(f"""\
    directives:
    - add_model:
        name: sawyer
        file: {SAWYER_URL}
    - add_weld:
        parent: world
        child: sawyer::base{weld}
    """)


#: Directives for the robot alone, base welded at the world origin (model instance "sawyer").
SAWYER_ALONE_DIRECTIVES = sawyer_alone_directives()
#: Name of the robot's model instance in our scenes.
DEFAULT_MODEL_INSTANCE = "sawyer"
#: The arm joints, in planning-state order.
JOINT_NAMES = tuple(f"right_j{i}" for i in range(7))
#: The end-effector frame E.
END_EFFECTOR_FRAME = "right_hand"
#: The robot base frame B (the frame of the recorded poses).
BASE_FRAME = "base"
#: Start configuration of the pouring domain (rad), from the authors' setup.
POURING_START_Q = np.array([0.4523310546875, 0.8259462890625, -1.3458369140625, 0.3512138671875,
                            1.7002646484375, -0.7999306640625, -1.324783203125])


def build_robot_diagram(*, scene: str | os.PathLike | None = None, scene_text: str | None = None,
                        time_step: float = 0.0, meshcat=None,
                        meshcat_prefix: str = "scene") -> RobotDiagram:
    """Builds a finalized RobotDiagram (MultibodyPlant + SceneGraph) from model directives.

    Args:
        scene: a ``.dmd.yaml`` file as ``package://ipd_drake_models/...`` URL, path relative to
            the models folder, or absolute path. Defaults to :data:`TABLETOP_SCENE_URL` when
            ``scene_text`` is not given either.
        scene_text: the directives as YAML text instead of a file (exclusive with ``scene``).
        time_step: the plant's time step (s); 0 for a continuous plant (planning needs no more).
        meshcat: optional ``pydrake.geometry.Meshcat``: a MeshcatVisualizer of the illustration
            geometry is added to the diagram (for replays; planning diagrams take none).
        meshcat_prefix: the Meshcat path of that visualizer.

    Returns:
        The built diagram; ``diagram.plant()`` is finalized. Note that a
        ``SceneGraphCollisionChecker`` takes ownership of the diagram passed as its ``model``;
        use ``checker.plant()`` afterwards.

    Raises:
        ValueError: both ``scene`` and ``scene_text`` given.
        FileNotFoundError: the scene file is missing.
    """
    if scene is not None and scene_text is not None:
        raise ValueError("give scene or scene_text, not both")
    if scene_text is not None:
        directives = LoadModelDirectivesFromString(scene_text)
        where = "<scene_text>"
    else:
        path = resources.find_resource(scene if scene is not None else TABLETOP_SCENE_URL)
        directives = LoadModelDirectives(str(path))
        where = str(path)
    builder = RobotDiagramBuilder(time_step=time_step)
    resources.configure_parser(builder.parser())
    ProcessModelDirectives(directives, builder.parser())
    builder.plant().Finalize()
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
        MeshcatVisualizer.AddToBuilder(
            builder.builder(), builder.scene_graph(), meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration, prefix=meshcat_prefix))
    _logger.debug(f"built robot diagram from {where}: {builder.plant().num_positions()} positions")
    return builder.Build()


def make_collision_checker(robot_diagram: RobotDiagram, *,
                           model_instance_names: tuple[str, ...] = (DEFAULT_MODEL_INSTANCE,),
                           edge_step_size: float = 0.05, env_collision_padding: float = 0.0,
                           self_collision_padding: float = 0.0) -> SceneGraphCollisionChecker:
    """A SceneGraphCollisionChecker over the given robot model instances.

    The checker takes ownership of ``robot_diagram``: afterwards reach the plant through
    ``checker.plant()``. The checker does not enforce joint limits.

    Args:
        robot_diagram: from :func:`build_robot_diagram`.
        model_instance_names: the model instances that move (the robot).
        edge_step_size: interpolation step for edge checks (rad of the default L2 distance);
            must be positive (Drake aborts without one).
        env_collision_padding: padding (m) between robot and environment.
        self_collision_padding: padding (m) between robot bodies.
    """
    if not (np.isfinite(edge_step_size) and edge_step_size > 0):
        raise ValueError(f"edge_step_size must be a positive number, got {edge_step_size!r}")
    plant = robot_diagram.plant()
    instances = []
    for name in model_instance_names:
        if not plant.HasModelInstanceNamed(name):
            raise ValueError(f"no model instance named {name!r} in the plant")
        instances.append(plant.GetModelInstanceByName(name))
    return SceneGraphCollisionChecker(
        model=robot_diagram, robot_model_instances=instances, edge_step_size=edge_step_size,
        env_collision_padding=env_collision_padding,
        self_collision_padding=self_collision_padding)


class SawyerKinematics:
    """Forward kinematics and Jacobian of the Sawyer's ``right_hand`` frame, from a private context.

    Each call sets the seven arm joints of the plant's dedicated context (other positions of the
    plant keep their default values) and evaluates Drake's kinematics; a call with the same q as
    the previous one reuses Drake's cached kinematics (e.g. X_WE then jacobian). Not thread-safe:
    give each thread its own instance.

    Attributes:
        joint_names: (7,) arm joint names, the order of q.
        lower: (7,) lower joint limits (rad).
        upper: (7,) upper joint limits (rad).
    """

    def __init__(self, plant: MultibodyPlant, *, model_instance: str = DEFAULT_MODEL_INSTANCE,
                 joint_names: tuple[str, ...] = JOINT_NAMES,
                 end_effector_frame: str = END_EFFECTOR_FRAME, base_frame: str = BASE_FRAME):
        """Looks up joints and frames in ``plant`` (finalized) and creates its own context.

        Args:
            plant: a finalized MultibodyPlant holding the Sawyer, e.g. ``diagram.plant()`` or
                ``checker.plant()``. The instance keeps a reference to it.
            model_instance: the Sawyer's model instance name.
            joint_names: the arm joints in the order of q (each a 1-DoF joint).
            end_effector_frame: the frame E whose pose and Jacobian are computed.
            base_frame: the robot base frame B (pose of the recorded demonstrations).

        Raises:
            ValueError: plant not finalized, or a name not found.
        """
        if not plant.is_finalized():
            raise ValueError("the plant must be finalized")
        if not plant.HasModelInstanceNamed(model_instance):
            raise ValueError(f"no model instance named {model_instance!r} in the plant")
        instance = plant.GetModelInstanceByName(model_instance)
        q_index, v_index, lower, upper = [], [], [], []
        for name in joint_names:
            if not plant.HasJointNamed(name, instance):
                raise ValueError(f"model instance {model_instance!r} has no joint {name!r}")
            joint = plant.GetJointByName(name, instance)
            if joint.num_positions() != 1 or joint.num_velocities() != 1:
                raise ValueError(f"joint {name!r} is not a 1-DoF joint")
            q_index.append(joint.position_start())
            v_index.append(joint.velocity_start())
            lower.append(joint.position_lower_limits()[0])
            upper.append(joint.position_upper_limits()[0])
        for frame_name in (end_effector_frame, base_frame):
            if not plant.HasFrameNamed(frame_name, instance):
                raise ValueError(f"model instance {model_instance!r} has no frame {frame_name!r}")
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._frame_W = plant.world_frame()
        self._frame_E = plant.GetFrameByName(end_effector_frame, instance)
        self._frame_B = plant.GetFrameByName(base_frame, instance)
        self._q_index = np.array(q_index, dtype=int)
        self._v_index = np.array(v_index, dtype=int)
        self._nq = len(q_index)
        # Fast path: the plant's whole position vector is exactly our q, in order.
        self._whole_q = (plant.num_positions() == self._nq
                         and np.array_equal(self._q_index, np.arange(self._nq)))
        self._whole_v = (plant.num_velocities() == self._nq
                         and np.array_equal(self._v_index, np.arange(self._nq)))
        self._q_plant = plant.GetPositions(self._context).copy()
        self._p_EoEo = np.zeros(3)
        self._ones = np.ones(self._nq)
        self._last_q_key = None  # bytes of the q last written into the context
        self.joint_names = tuple(joint_names)
        self.lower = np.array(lower, dtype=float)
        self.upper = np.array(upper, dtype=float)
        self.lower.flags.writeable = False
        self.upper.flags.writeable = False

    @property
    def plant(self) -> MultibodyPlant:
        return self._plant

    @property
    def num_joints(self) -> int:
        return self._nq

    @property
    def frame_E(self):
        """The end-effector frame (``right_hand``)."""
        return self._frame_E

    @property
    def frame_B(self):
        """The robot base frame (``base``)."""
        return self._frame_B

    def validate(self, q) -> np.ndarray:
        """Returns q as a float array of shape (7,).

        Raises:
            ValueError: q is not 7 numbers, or has a NaN or infinite entry.
        """
        try:
            q = np.asarray(q, dtype=float)
        except (TypeError, ValueError) as e:
            raise ValueError(f"q must be {self._nq} numbers: {e}") from None
        if q.shape != (self._nq,):
            raise ValueError(f"q must have shape ({self._nq},), got {q.shape}")
        # sum(q) is NaN/inf when an entry is (a dot product: 0.4 us, vs 0.9 us for
        # isfinite().all()); confirm element-wise only then, so that a sum overflowing near
        # 1e308 does not reject finite values.
        if not math.isfinite(q.dot(self._ones)) and not np.isfinite(q).all():
            raise ValueError(f"q has a NaN or infinite value: {q}")
        return q

    def _set(self, q) -> None:
        q = self.validate(q)
        key = q.tobytes()
        if key == self._last_q_key:
            return  # same q as the previous call: Drake's cached kinematics are still valid
        if self._whole_q:
            self._plant.SetPositions(self._context, q)
        else:
            self._q_plant[self._q_index] = q
            self._plant.SetPositions(self._context, self._q_plant)
        self._last_q_key = key

    def _jacobian_now(self) -> np.ndarray:
        J = self._plant.CalcJacobianSpatialVelocity(
            self._context, JacobianWrtVariable.kV, self._frame_E, self._p_EoEo, self._frame_W,
            self._frame_W)
        return J if self._whole_v else J[:, self._v_index]

    def X_WE(self, q) -> RigidTransform:
        """Pose of ``right_hand`` in the world for joint angles q (7,) rad."""
        self._set(q)
        return self._plant.CalcRelativeTransform(self._context, self._frame_W, self._frame_E)

    def p_WE(self, q) -> np.ndarray:
        """(3,) position of ``right_hand`` in the world (m)."""
        return self.X_WE(q).translation()

    def X_BE(self, q) -> RigidTransform:
        """Pose of ``right_hand`` in the robot base frame: what the demonstrations record."""
        self._set(q)
        return self._plant.CalcRelativeTransform(self._context, self._frame_B, self._frame_E)

    def X_WB(self) -> RigidTransform:
        """Pose of the robot base frame in the world (constant when the base is welded)."""
        return self._plant.CalcRelativeTransform(self._context, self._frame_W, self._frame_B)

    def jacobian(self, q) -> np.ndarray:
        """(6, 7) spatial Jacobian of ``right_hand``'s origin, measured and expressed in W.

        Rows 0-2 are the angular velocity w_WE, rows 3-5 the translational velocity v_WE
        (Drake's CalcJacobianSpatialVelocity order); columns follow :attr:`joint_names`.
        """
        self._set(q)
        return self._jacobian_now()

    def pose_and_jacobian(self, q) -> tuple[RigidTransform, np.ndarray]:
        """X_WE(q) and jacobian(q) from a single position update (cheaper than both calls)."""
        self._set(q)
        X_WE = self._plant.CalcRelativeTransform(self._context, self._frame_W, self._frame_E)
        return X_WE, self._jacobian_now()

    def within_limits(self, q, *, tolerance: float = 0.0) -> bool:
        """True when lower - tolerance <= q <= upper + tolerance for every joint."""
        q = self.validate(q)
        return bool(np.all(q >= self.lower - tolerance) and np.all(q <= self.upper + tolerance))
