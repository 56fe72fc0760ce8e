"""The task half of an env: the object, the goal, success and reward - independent of the robot."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from gymnasium_robotics.utils.rotations import mat2euler

from tbc.envs.robot import ObjectState, Robot
from tbc.envs.task_spec import TaskSpec

__all__ = ["ObjectConfig", "Task"]


@dataclass(frozen=True)
class ObjectConfig:
    """The manipulated object.

    Args:
        shape: ``"box"`` or ``"sphere"``.
        half_size: Half edge of the cube or sphere radius, metres.
        mass: kg.
        friction: MuJoCo (slide, torsion, roll) friction.

    Example:
        >>> from tbc.envs.tasks import ObjectConfig
        >>> ObjectConfig("sphere", 0.025, 2.0).shape
        'sphere'
    """

    shape: str = "box"
    half_size: float = 0.025
    mass: float = 2.0
    friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)

    def __post_init__(self) -> None:
        if self.shape not in ("box", "sphere"):
            raise ValueError(f"ObjectConfig.shape must be 'box' or 'sphere', got {self.shape!r}")
        if not self.half_size > 0 or not self.mass > 0:
            raise ValueError(f"ObjectConfig half_size and mass must be > 0, got {self.half_size}, {self.mass}")


class Task:
    """Base task: one free object on the table and a 3-D goal for its position.

    Subclasses set :attr:`name`, :attr:`grasping` (whether the robot needs its gripper) and
    :attr:`lifted_goals` (half of the goals in the air), and may add bodies (:meth:`add_to_spec`) and
    per-step logic (:meth:`after_step`). Positions in a :class:`~tbc.envs.TaskSpec` are in the table frame;
    the task converts them with the robot's table-top centre.

    Args:
        obj: The object; defaults to a 5 cm, 2 kg cube.

    Example:
        >>> from tbc.envs.tasks import PushTask
        >>> PushTask().name, PushTask().grasping
        ('Push', False)
    """

    name = "Task"
    grasping = True
    lifted_goals = False

    def __init__(self, obj: ObjectConfig | None = None) -> None:
        self.obj = obj or ObjectConfig()
        self.spec: TaskSpec | None = None

    # -- scene -------------------------------------------------------------------------------
    def add_to_spec(self, spec: mujoco.MjSpec, robot: Robot) -> None:
        """Add the object (free joint) and the goal marker to the robot's scene."""
        o = self.obj
        # Off stage (1.5 m up) until a reset places it, so it never disturbs the robot's settling.
        body = spec.worldbody.add_body(name="object0", pos=robot.to_world([0.0, 0.0, 1.5]))
        body.add_freejoint(name="object0:joint")
        geom_type = mujoco.mjtGeom.mjGEOM_BOX if o.shape == "box" else mujoco.mjtGeom.mjGEOM_SPHERE
        body.add_geom(
            name="object0",
            type=geom_type,
            size=[o.half_size] * 3,
            mass=o.mass,
            friction=list(o.friction),
            condim=6 if o.shape == "sphere" else 3,
            rgba=[0.2, 0.2, 0.2, 1.0] if o.shape == "box" else [0.15, 0.3, 0.7, 1.0],
        )
        body.add_site(name="object0", size=[0.01] * 3, rgba=[1, 0, 0, 0])
        spec.worldbody.add_site(
            name="target0",
            pos=robot.to_world([0.0, 0.0, 0.1]),
            size=[0.02] * 3,
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            rgba=[1, 0, 0, 0.5],
        )

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData, robot: Robot) -> None:
        """Resolve ids after compiling."""
        self._robot = robot
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "object0:joint")
        self._obj_qpos = int(model.jnt_qposadr[joint])
        self._obj_qvel = int(model.jnt_dofadr[joint])
        self._obj_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object0")
        self.obj_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "object0")
        self.target_site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "target0")

    # -- task specs --------------------------------------------------------------------------
    def rest_height(self) -> float:
        """Table-frame z of the object centre when it rests on the table."""
        return self.obj.half_size

    def sample_start(self, rng: np.random.Generator, robot: Robot) -> tuple[np.ndarray, dict[str, float]]:
        """Object start (table frame) and variant state: uniform around the workspace centre."""
        ws = robot.workspace
        center = np.asarray(ws.center)
        while True:
            xy = center + rng.uniform(-ws.object_range, ws.object_range, size=2)
            if np.linalg.norm(xy - center) >= ws.min_object_distance and self._start_allowed(xy):
                return np.array([xy[0], xy[1], self.rest_height()]), {}

    def _start_allowed(self, xy: np.ndarray) -> bool:
        return True

    def sample_goal(self, rng: np.random.Generator, robot: Robot) -> np.ndarray:
        """Goal (table frame): uniform square around the centre, lifted for half the episodes if enabled."""
        ws = robot.workspace
        xy = np.asarray(ws.center) + rng.uniform(-1.0, 1.0, size=2) * np.asarray(ws.goal_range)
        z = self.obj.half_size
        if self.lifted_goals and rng.uniform() < 0.5:
            z += rng.uniform(*ws.goal_height)
        return np.array([xy[0], xy[1], z])

    def sample_spec(self, rng: np.random.Generator, robot: Robot) -> TaskSpec:
        """A random :class:`~tbc.envs.TaskSpec` from this robot's distribution."""
        start, extra = self.sample_start(rng, robot)
        return TaskSpec(object_pos=start, goal=self.sample_goal(rng, robot), extra=extra)

    def validate_spec(self, spec: TaskSpec, robot: Robot) -> None:
        """Raise ``ValueError`` naming the field if the spec is off the table or out of reach."""
        hx, hy = robot.table_half_size
        r = self.obj.half_size
        x, y, _ = spec.object_pos
        if abs(x) > hx - r or abs(y) > hy - r:
            raise ValueError(
                f"TaskSpec.object_pos {spec.object_pos.tolist()} is off the table: |x| <= {hx - r:.3f}, "
                f"|y| <= {hy - r:.3f} m in the table frame"
            )
        ws = robot.workspace
        for field, value in (("object_pos", spec.object_pos), ("goal", spec.goal)):
            if not ws.contains(value):
                raise ValueError(
                    f"TaskSpec.{field} {np.round(value, 4).tolist()} is out of reach of {robot.name}: "
                    f"allowed box {list(ws.reach_low)} .. {list(ws.reach_high)} (table frame)"
                )
        if spec.goal[2] < r - 0.01:
            raise ValueError(f"TaskSpec.goal z={spec.goal[2]:.3f} is below the table surface (min {r - 0.01:.3f})")

    def apply_spec(self, model: mujoco.MjModel, data: mujoco.MjData, spec: TaskSpec) -> None:
        """Place the object for ``spec`` (a resting object is put on the table at this object's height)."""
        self.spec = spec
        pos = spec.object_pos.copy()
        if pos[2] < 0.02 + self.obj.half_size:
            pos[2] = self.rest_height()
        self.place_object(data, pos, spec.object_quat)
        model.site_pos[self.target_site] = self._robot.to_world(spec.goal)

    def place_object(self, data: mujoco.MjData, pos_table: np.ndarray, quat: np.ndarray) -> None:
        """Teleport the object to a table-frame pose with zero velocity."""
        q = self._obj_qpos
        data.qpos[q : q + 3] = self._robot.to_world(pos_table)
        data.qpos[q + 3 : q + 7] = quat
        data.qvel[self._obj_qvel : self._obj_qvel + 6] = 0.0

    def move_object(self, data: mujoco.MjData, pos_table: np.ndarray) -> None:
        """Teleport the object to a table-frame position, keeping its orientation, with zero velocity."""
        q = self._obj_qpos
        self.place_object(data, pos_table, data.qpos[q + 3 : q + 7].copy())

    # -- per step ----------------------------------------------------------------------------
    def after_step(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Variant logic run after each env step (button release, ...)."""

    def object_state(self, data: mujoco.MjData) -> ObjectState:
        """World-frame object state from its free joint."""
        q, v = self._obj_qpos, self._obj_qvel
        mat = data.xmat[self._obj_body].reshape(3, 3)
        return ObjectState(
            pos=data.qpos[q : q + 3].copy(),
            euler=mat2euler(mat),
            velp=data.qvel[v : v + 3].copy(),
            velr=mat @ data.qvel[v + 3 : v + 6],
        )

    def goal_world(self) -> np.ndarray:
        """The current goal in the world frame."""
        if self.spec is None:
            raise RuntimeError("no task yet: call reset() first")
        return self._robot.to_world(self.spec.goal)
