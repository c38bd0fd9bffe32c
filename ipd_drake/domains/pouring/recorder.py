"""Recording pouring demonstrations in the browser: the Sawyer's hand under a person's keys.

Every key press commands a small twist of ``right_hand`` (the frame the constraints and the
recordings refer to), in the **world** axes through the hand's origin: W / S move it 1 cm
forward / back (world x), A / D left / right (y), Q / E up / down (z); I / K tilt the cup
forward / back (about world y), U / O left / right (about world x), J / L turn it left / right
about the vertical (which keeps an upright cup upright). The presses of one tick add up to one
twist that moves a commanded pose of the hand; the hand follows it at up to 0.5 m/s and 90 deg/s
(a burst of presses is carried out in full). Drake's ``DoDifferentialInverseKinematics`` turns
each tick's share into joint velocities (``time_step`` 1 / rate), with the joint position
limits (a margin inside) and the joint velocity limits as constraints, so a step never leaves
the limits: a step toward a limit is shortened or refused ("right_j5 at its limit"). A step
whose end, or the straight joint-space edge to it, collides (the arm or the cup against the
table, the receptacle, the boxes; the arm against itself) is refused with the bodies named
("the cup would touch lower_box"); the arm stays.

A gamepad drives the same twist continuously (the left stick x / y, the right stick z and turn,
the shoulder buttons and triggers tilt). The scene is the domain's workcell (with
``--obstacle``, the narrow-gap box); the constraint regions are drawn as the demonstrators were
asked to keep them (the demonstration-time definitions ``demos inspect`` judges by): a 15 deg
cone over the cup for 1 upright, a 0.075 m column over the receptacle for 2 centred, the plane
z = 0.15 m for 3 height; the cup's axis is green while every annotated constraint holds, purple
while one does not.
"""

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.geometry import Box, Cylinder, Meshcat, MeshcatCone, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsParameters,
    DifferentialInverseKinematicsStatus,
    DoDifferentialInverseKinematics,
)
from pydrake.multibody.tree import BodyIndex

from ipd_drake.domains.pouring.constraints import (
    DOMAIN_NAME,
    PouringConstraints,
    PouringConstraintsConfig,
)
from ipd_drake.domains.pouring.scene import POURING_START_Q, ROBOT_MODEL_INSTANCES, scene_url
from ipd_drake.recording.driver import KeyBinding, StepResult
from ipd_drake.robots import sawyer
from ipd_drake.robots.scenes import (
    build_robot_diagram,
    checked_collision_query,
    make_collision_checker,
)

#: Short names of the constraints, for the GUI.
CONSTRAINT_NAMES = {1: "upright (within 15°)", 2: "centred over the bowl", 3: "high (z ≥ 0.15 m)"}
# Twist directions per command: (angular x, y, z, linear x, y, z) in the world frame.
_TWISTS = {
    "x+": (0, 0, 0, 1, 0, 0), "x-": (0, 0, 0, -1, 0, 0),
    "y+": (0, 0, 0, 0, 1, 0), "y-": (0, 0, 0, 0, -1, 0),
    "z+": (0, 0, 0, 0, 0, 1), "z-": (0, 0, 0, 0, 0, -1),
    "tilt_forward": (0, 1, 0, 0, 0, 0), "tilt_back": (0, -1, 0, 0, 0, 0),
    "tilt_left": (-1, 0, 0, 0, 0, 0), "tilt_right": (1, 0, 0, 0, 0, 0),
    "turn_left": (0, 0, 1, 0, 0, 0), "turn_right": (0, 0, -1, 0, 0, 0),
}
#: The keys (every one a button of the GUI).
KEY_BINDINGS = (
    KeyBinding("forward, +x (W)", "KeyW", "x+"),
    KeyBinding("back, -x (S)", "KeyS", "x-"),
    KeyBinding("left, +y (A)", "KeyA", "y+"),
    KeyBinding("right, -y (D)", "KeyD", "y-"),
    KeyBinding("up, +z (Q)", "KeyQ", "z+"),
    KeyBinding("down, -z (E)", "KeyE", "z-"),
    KeyBinding("tilt forward (I)", "KeyI", "tilt_forward"),
    KeyBinding("tilt back (K)", "KeyK", "tilt_back"),
    KeyBinding("tilt left (U)", "KeyU", "tilt_left"),
    KeyBinding("tilt right (O)", "KeyO", "tilt_right"),
    KeyBinding("turn left (J)", "KeyJ", "turn_left"),
    KeyBinding("turn right (L)", "KeyL", "turn_right"),
)
# The d-pad steps the hand in x and y (standard gamepad layout).
_GAMEPAD_BUTTONS = {12: "x+", 13: "x-", 14: "y+", 15: "y-"}
# Drawing: the cone over the cup (m), the cup-axis bar (m), the centring column's z span (m).
_CONE_HEIGHT_M = 0.25
_AXIS_LENGTH_M = 0.25
_COLUMN_Z_M = (-0.23, 0.65)
_CUP_CENTRE_E = np.array([0.0, 0.0, 0.10])  # the cup's centre in right_hand's frame (scene)


@dataclasses.dataclass
class PouringRecorderOptions:
    """How the Sawyer's hand is driven."""

    # With the narrow-gap collision object (the paper's obstacle condition).
    obstacle: bool = False
    # Translation of right_hand per key press (m).
    step_m: float = 0.01
    # Rotation per key press (deg).
    turn_deg: float = 2.0
    # The hand follows the presses at most this fast (m/s); a held key (about 30 presses per
    # second) asks for 0.3 m/s.
    max_speed_m_s: float = 0.5
    # ... and turns or tilts at most this fast (deg/s).
    max_turn_rate_deg_s: float = 90.0
    # Gamepad: a stick fully deflected moves the hand this fast (m/s).
    speed_m_s: float = 0.15
    # Gamepad: full deflection turns or tilts this fast (deg/s).
    turn_rate_deg_s: float = 30.0
    # Steps stay this far inside every joint limit (rad).
    joint_limit_margin_rad: float = 0.01
    # Recording rate when none is given (Hz; the authors' pouring recordings are 20 Hz).
    rate_hz: float = 20.0

    def validate(self) -> None:
        for name in ("step_m", "turn_deg", "max_speed_m_s", "max_turn_rate_deg_s", "speed_m_s",
                     "turn_rate_deg_s", "rate_hz"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        if not 0 <= self.joint_limit_margin_rad < 0.5:
            raise ValueError(f"joint_limit_margin_rad must be in [0, 0.5), got "
                             f"{self.joint_limit_margin_rad!r}")


class PouringDriver:
    """The Sawyer of the pouring workcell under a person's keys (a
    :class:`~ipd_drake.recording.driver.RecordingDriver`)."""

    domain = DOMAIN_NAME
    configuration_names = sawyer.JOINT_NAMES
    constraint_names = CONSTRAINT_NAMES
    key_bindings = KEY_BINDINGS
    gamepad_buttons = _GAMEPAD_BUTTONS

    def __init__(self, options: PouringRecorderOptions | None = None):
        self.options = options or PouringRecorderOptions()
        self.options.validate()
        self.default_rate_hz = self.options.rate_hz
        self.scene = scene_url(self.options.obstacle)
        self.checker = make_collision_checker(
            build_robot_diagram(scene=self.scene), model_instance_names=ROBOT_MODEL_INSTANCES,
            edge_step_size=sawyer.EDGE_STEP_SIZE_RAD)
        self.kinematics = sawyer.SawyerKinematics(self.checker.plant())
        # Judged as the demonstrators were asked (and as demos inspect judges).
        self.constraints = PouringConstraints(self.kinematics,
                                              PouringConstraintsConfig.demonstration_time())
        margin = self.options.joint_limit_margin_rad
        self.lower = np.asarray(self.kinematics.lower) + margin
        self.upper = np.asarray(self.kinematics.upper) - margin
        plant = self.checker.plant()
        v_max = []
        for instance, name in self.kinematics.joints:
            joint = plant.GetJointByName(name, plant.GetModelInstanceByName(instance))
            v_max.append(float(joint.velocity_upper_limits()[0]))
        self.velocity_limit = np.array(v_max)
        self._q = np.array(POURING_START_Q, dtype=float)
        if not self._valid(self._q):
            raise ValueError("the pouring start configuration collides or leaves the limits")
        self._target: RigidTransform | None = None  # the commanded pose of right_hand
        self._visual = None
        self._shown = {}

    @property
    def q(self) -> np.ndarray:
        return self._q.copy()

    def reset(self) -> np.ndarray:
        self._q = np.array(POURING_START_Q, dtype=float)
        self._target = None
        return self.q

    # ------------------------------------------------------------------ motion
    def _valid(self, q: np.ndarray) -> bool:
        full = self.kinematics.full_positions(q)
        return bool(np.all(q >= self.lower - 1e-9) and np.all(q <= self.upper + 1e-9)
                    and checked_collision_query(self.checker.CheckConfigCollisionFree, full))

    def _collision_reason(self, q: np.ndarray) -> str:
        plant = self.checker.plant()
        clearance = self.checker.CalcRobotClearance(self.kinematics.full_positions(q), 0.002)
        distances = clearance.distances()
        if len(distances) == 0:
            return "the step would pass through a collision"
        i = int(np.argmin(distances))
        a = plant.get_body(BodyIndex(int(clearance.robot_indices()[i]))).name()
        b = plant.get_body(BodyIndex(int(clearance.other_indices()[i]))).name()
        a = "the cup" if a == "cup" else f"the arm's {a}"
        return f"{a} would touch {b}"

    def _limit_reason(self, q: np.ndarray, J: np.ndarray, V: np.ndarray, dt: float) -> str:
        v = np.linalg.lstsq(J, V, rcond=None)[0]
        q_try = q + v * dt
        names = [self.configuration_names[i] for i in range(len(q))
                 if q_try[i] < self.lower[i] or q_try[i] > self.upper[i]]
        if names:
            return f"{', '.join(names)} at {'its' if len(names) == 1 else 'their'} limit"
        return "the arm cannot move the hand that way here"

    def twist(self, commands: Sequence[str]) -> np.ndarray:
        """(6,) world-frame displacement [rotation rad; translation m] of the commands."""
        turn, step = math.radians(self.options.turn_deg), self.options.step_m
        out = np.zeros(6)
        for c in commands:
            if c in _TWISTS:
                d = np.asarray(_TWISTS[c], dtype=float)
                out += np.concatenate([d[:3] * turn, d[3:] * step])
        return out

    def _pose_error(self, X_WE: RigidTransform) -> np.ndarray:
        """(6,) [rotation vector; translation] from X_WE to the commanded pose, world frame."""
        R_err = self._target.rotation().multiply(X_WE.rotation().inverse())
        angle_axis = R_err.ToAngleAxis()
        return np.concatenate([angle_axis.axis() * angle_axis.angle(),
                               self._target.translation() - X_WE.translation()])

    def _per_press(self, e: np.ndarray) -> np.ndarray:
        """A twist in key presses (rotation / turn_deg, translation / step_m)."""
        return np.concatenate([e[:3] / math.radians(self.options.turn_deg),
                               e[3:] / self.options.step_m])

    def apply(self, commands: Sequence[str], *, motion: np.ndarray | None, dt_s: float,
              active: frozenset[int]) -> StepResult:
        """Moves the commanded hand pose by the commands, then one differential-IK step of the
        hand toward it.

        Every press moves a commanded pose of right_hand; the hand follows it at up to
        ``max_speed_m_s`` and ``max_turn_rate_deg_s`` (so a burst of presses is carried out in
        full, over a few ticks), asking each step for the way from the actual pose to the
        commanded one: no drift from linearisation, as open-loop velocity steps would have
        (about 3 % of the distance). When a step is refused (no solution, a collision) or
        makes less than half the progress asked for (a joint limit), the commanded pose is put
        back onto the hand, so that a reversed key moves it at once.
        """
        q = self._q
        X_WE, J = self.kinematics.pose_and_jacobian(q)
        if self._target is None:
            self._target = X_WE
        displacement = self.twist(commands)
        if motion is not None:
            displacement = displacement + np.asarray(motion, dtype=float)
        if displacement.any():
            w = displacement[:3]
            R_step = (RotationMatrix(AngleAxis(np.linalg.norm(w), w / np.linalg.norm(w)))
                      if w.any() else RotationMatrix())
            self._target = RigidTransform(R_step.multiply(self._target.rotation()),
                                          self._target.translation() + displacement[3:])
        error = self._pose_error(X_WE)
        if np.linalg.norm(self._per_press(error)) < 0.05:
            return StepResult()  # there (within 5 % of a press)
        # This tick's share of the way, within the speed limits.
        request = error.copy()
        for rows, limit in ((slice(0, 3), math.radians(self.options.max_turn_rate_deg_s)),
                            (slice(3, 6), self.options.max_speed_m_s)):
            norm = np.linalg.norm(request[rows])
            if norm > limit * dt_s:
                request[rows] *= limit * dt_s / norm
        V = request / dt_s
        params = DifferentialInverseKinematicsParameters(len(q), len(q))
        params.set_time_step(dt_s)
        params.set_nominal_joint_position(q)
        params.set_joint_position_limits((self.lower, self.upper))
        params.set_joint_velocity_limits((-self.velocity_limit, self.velocity_limit))
        result = DoDifferentialInverseKinematics(q, np.zeros(len(q)), V, J, params)
        if (result.status != DifferentialInverseKinematicsStatus.kSolutionFound
                or result.joint_velocities is None):
            self._target = X_WE
            return StepResult(refused=self._limit_reason(q, J, V, dt_s))
        q_next = np.clip(q + np.asarray(result.joint_velocities).ravel() * dt_s, self.lower,
                         self.upper)
        full, full_next = self.kinematics.full_positions(q), self.kinematics.full_positions(
            q_next)
        if not (checked_collision_query(self.checker.CheckConfigCollisionFree, full_next)
                and checked_collision_query(self.checker.CheckEdgeCollisionFree, full,
                                            full_next)):
            self._target = X_WE
            return StepResult(refused=self._collision_reason(q_next))
        self._q = q_next
        X_next = self.kinematics.X_WE(q_next)
        asked = self._per_press(request)
        made = self._per_press(error - self._pose_error(X_next))
        if made.dot(asked) < 0.5 * asked.dot(asked):
            self._target = X_next
            return StepResult(moved=True, refused=self._limit_reason(q, J, V, dt_s))
        return StepResult(moved=True)

    def gamepad_motion(self, axes: Sequence[float], button_values: Sequence[float],
                       dt_s: float) -> np.ndarray | None:
        ax = list(axes) + [0.0] * (4 - len(axes))
        b = list(button_values) + [0.0] * (8 - len(button_values))
        v = self.options.speed_m_s * dt_s
        w = math.radians(self.options.turn_rate_deg_s) * dt_s
        # Sticks: y is positive down. Left: forward/back and left/right; right: up/down, turn.
        motion = np.array([(b[5] - b[4]) * w, (b[7] - b[6]) * w, -ax[2] * w,
                           -ax[1] * v, -ax[0] * v, -ax[3] * v])
        return motion if motion.any() else None

    def kept(self, active: frozenset[int]) -> dict[int, bool]:
        return {cid: self.constraints.satisfied((cid,), self._q) for cid in active
                if cid in CONSTRAINT_NAMES}

    # ------------------------------------------------------------------ drawing
    def draw(self, meshcat: Meshcat) -> None:
        self._visual = build_robot_diagram(scene=self.scene, meshcat=meshcat,
                                           meshcat_prefix="recorder/scene")
        self._context = self._visual.CreateDefaultContext()
        self._plant = self._visual.plant()
        self._plant_context = self._plant.GetMyMutableContextFromRoot(self._context)
        self._instance = self._plant.GetModelInstanceByName(sawyer.DEFAULT_MODEL_INSTANCE)
        c = self.constraints.config
        for state, alpha in (("on", 0.35), ("off", 0.08)):
            meshcat.SetObject(f"recorder/regions/c2/{state}",
                              Cylinder(c.centring_bound_m, _COLUMN_Z_M[1] - _COLUMN_Z_M[0]),
                              Rgba(0.2, 0.8, 0.3, alpha))
            meshcat.SetTransform(f"recorder/regions/c2/{state}", RigidTransform(
                [c.receptacle_xy_m[0], c.receptacle_xy_m[1], sum(_COLUMN_Z_M) / 2]))
            meshcat.SetObject(f"recorder/regions/c3/{state}", Box(0.9, 1.6, 0.004),
                              Rgba(0.2, 0.45, 1.0, alpha))
            meshcat.SetTransform(f"recorder/regions/c3/{state}",
                                 RigidTransform([0.75, 0.0, c.min_height_m]))
            radius = _CONE_HEIGHT_M * math.tan(c.tilt_bound_rad)
            meshcat.SetObject(f"recorder/regions/c1/{state}",
                              MeshcatCone(_CONE_HEIGHT_M, radius, radius),
                              Rgba(1.0, 0.55, 0.0, alpha))
        meshcat.SetObject("recorder/refused", Sphere(0.06), Rgba(0.9, 0.1, 0.1, 0.5))
        meshcat.SetProperty("recorder/refused", "visible", False)
        meshcat.SetCameraPose(np.array([-0.3, 1.2, 1.1]), np.array([0.75, 0.05, -0.15]))
        self._shown = {}
        self.show(meshcat, active=frozenset(), refused=False)

    def _axis_colour(self, active: frozenset[int]) -> Rgba:
        if not active:
            return Rgba(0.3, 0.3, 0.3, 1.0)
        return Rgba(0.1, 0.75, 0.2, 1.0) if all(self.kept(active).values()) else \
            Rgba(0.6, 0.1, 0.8, 1.0)

    def show(self, meshcat: Meshcat, *, active: frozenset[int], refused: bool) -> None:
        # Every message makes the browser render a frame: send only changes.
        shown = self._shown
        q = tuple(self._q)
        if shown.get("q") != q:
            self._plant.SetPositions(self._plant_context, self._instance, self._q)
            self._visual.ForcedPublish(self._context)
            X_WE = self.kinematics.X_WE(self._q)
            p_cup = X_WE.multiply(_CUP_CENTRE_E)
            meshcat.SetTransform("recorder/regions/c1", RigidTransform(p_cup))
            axis = X_WE.rotation().multiply(self.constraints.cup_axis_E)
            R = RotationMatrix.MakeFromOneVector(axis, 2)  # its z axis along the cup's axis
            meshcat.SetTransform("recorder/cup_axis", RigidTransform(
                R, p_cup + 0.5 * _AXIS_LENGTH_M * axis))
            meshcat.SetTransform("recorder/refused", RigidTransform(X_WE.translation()))
            shown["q"] = q
        if shown.get("active") != active:
            for cid in CONSTRAINT_NAMES:
                meshcat.SetProperty(f"recorder/regions/c{cid}/on", "visible", cid in active)
                meshcat.SetProperty(f"recorder/regions/c{cid}/off", "visible",
                                    cid not in active)
            shown["active"] = active
        colour = self._axis_colour(active)
        key = (colour.r(), colour.g(), colour.b())
        if shown.get("axis") != key:
            meshcat.SetObject("recorder/cup_axis", Cylinder(0.004, _AXIS_LENGTH_M), colour)
            shown["axis"] = key
        if shown.get("refused") != refused:
            meshcat.SetProperty("recorder/refused", "visible", refused)
            shown["refused"] = refused

    def indicator_position(self) -> np.ndarray:
        return np.array([1.1, 0.7, -0.2])

    def status_text(self) -> str:
        tilt = math.degrees(self.constraints.tilt_rad(self._q))
        return f"tilt {tilt:.0f}°, z {self.constraints.height_m(self._q):.2f} m"

    def metadata(self) -> dict:
        return {"driver": "pouring right_hand twist (differential IK)", "scene": self.scene,
                **dataclasses.asdict(self.options)}

    def close(self) -> None:
        self._visual = self._context = self._plant = self._plant_context = None
