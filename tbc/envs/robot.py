"""The robot half of an env: actuation and the robot's own observation.

A :class:`Robot` builds its scene (robot + table) as a :class:`mujoco.MjSpec`; a
:class:`~tbc.envs.tasks.Task` adds objects and goals to it. Everything a task needs from a robot goes
through this interface, so one task definition runs on Fetch, YuMi and the Shadow Hand alike.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import mujoco
import numpy as np

from tbc.envs.task_spec import Workspace

__all__ = ["ObjectState", "Robot"]


@dataclass
class ObjectState:
    """World-frame state of the task object, handed to :meth:`Robot.observe`.

    Attributes:
        pos: Position (3,).
        euler: Orientation as xyz Euler angles (3,).
        velp: Linear velocity (3,), m/s.
        velr: Angular velocity (3,), rad/s, world frame.
    """

    pos: np.ndarray
    euler: np.ndarray
    velp: np.ndarray
    velr: np.ndarray


class Robot(ABC):
    """Interface every robot implements (see :class:`tbc.envs.fetch.FetchRobot` for a full example).

    Class attributes:
        name: Robot name used in env ids (``"Fetch"``, ``"YumiConstrained"`` ...).
        n_substeps: MuJoCo steps per env step.
        table_top_center: World position of the table-top centre (origin of the table frame).
        table_half_size: Half extents (x, y) of the table top.
        action_dim: Size of the action vector (all actions live in [-1, 1]).
        observation_dim: Size of the robot-specific observation vector.
        object_offset: Slice ``(start, stop)`` of ``object - grasp point`` in the observation vector.
        max_episode_steps: Default episode length.
        long_episode_steps: Episode length of the button and platform tasks.
        object_half_size: Half edge of this robot's cube (spheres have radius 0.025).
        object_mass: Object mass (kg).
        object_friction: Object friction (slide, torsion, roll).

    Example:
        >>> from tbc.envs.fetch import FetchRobot
        >>> robot = FetchRobot()
        >>> robot.action_dim, robot.observation_dim
        (4, 25)
    """

    name: str
    n_substeps: int
    table_top_center: np.ndarray
    table_half_size: tuple[float, float]
    action_dim: int
    observation_dim: int
    object_offset: tuple[int, int]
    max_episode_steps: int = 50
    long_episode_steps: int = 80
    object_half_size: float = 0.025
    object_mass: float = 2.0
    object_friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)

    @property
    @abstractmethod
    def workspace(self) -> Workspace:
        """Sampling and reach region in the table frame."""

    @abstractmethod
    def build_spec(self) -> mujoco.MjSpec:
        """Return the robot + table scene; tasks add their bodies to it before compiling."""

    def configure(self, *, grasping: bool) -> None:  # noqa: B027 - optional hook
        """Adapt to the task (e.g. Fetch blocks its fingers for Push). Called before :meth:`build_spec`."""

    @abstractmethod
    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Resolve ids in the compiled model and bring the robot to its rest configuration."""

    @abstractmethod
    def apply_action(self, model: mujoco.MjModel, data: mujoco.MjData, action: np.ndarray) -> None:
        """Write controls (and mocap targets) for one env step from an action in [-1, 1]."""

    def on_reset(self, model: mujoco.MjModel, data: mujoco.MjData, task, rng: np.random.Generator) -> bool:
        """Hook run at every reset after the task placed its object (e.g. reset controller targets or
        start with the object already grasped). Returns whether it changed the state."""
        return False

    def after_step(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:  # noqa: B027 - optional hook
        """Hook run after the substeps of an env step."""

    @abstractmethod
    def observe(self, model: mujoco.MjModel, data: mujoco.MjData, obj: ObjectState) -> np.ndarray:
        """The full observation vector (robot state and object state, in the robot's own layout)."""

    @abstractmethod
    def grip_pos(self, data: mujoco.MjData) -> np.ndarray:
        """World position of the grasp point (gripper, grasp centre or palm)."""

    def commanded_displacement(self, action: np.ndarray) -> np.ndarray | None:
        """World-frame motion of the grasp point that ``action`` commands for one step, for robots whose
        action is a Cartesian displacement re-centred on the gripper every step (``None`` otherwise)."""
        return None

    @abstractmethod
    def robot_geom_mask(self, model: mujoco.MjModel) -> np.ndarray:
        """Boolean mask over ``model.ngeom``: True for geoms that belong to the robot."""

    def finger_opening(self, data: mujoco.MjData) -> float:
        """Distance between the fingers [m], for rewards that test a grasp (``reward_type="stepped"``).

        Robots without a parallel gripper raise ``NotImplementedError``.
        """
        raise NotImplementedError(f"{self.name} reports no finger opening")

    # Helpers shared by implementations -------------------------------------------------------
    def to_world(self, p_table: np.ndarray) -> np.ndarray:
        """Table frame -> world (a pure translation in every tbc scene)."""
        return np.asarray(p_table, dtype=np.float64) + self.table_top_center

    def to_table(self, p_world: np.ndarray) -> np.ndarray:
        """World -> table frame."""
        return np.asarray(p_world, dtype=np.float64) - self.table_top_center

    @staticmethod
    def subtree_geom_mask(model: mujoco.MjModel, root_body: int) -> np.ndarray:
        """Mask of the geoms in the body subtree rooted at ``root_body``."""
        body_in = np.zeros(model.nbody, dtype=bool)
        for b in range(model.nbody):
            a = b
            while a > 0 and a != root_body:
                a = model.body_parentid[a]
            body_in[b] = a == root_body and b != 0
        return body_in[model.geom_bodyid]
