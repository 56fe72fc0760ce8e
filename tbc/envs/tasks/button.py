"""Pick & Place with a button: the object appears at its start only once the robot touches the button."""

from __future__ import annotations

import mujoco
import numpy as np

from tbc.envs.robot import Robot
from tbc.envs.task_spec import TaskSpec
from tbc.envs.tasks.basic import PickAndPlaceTask

__all__ = ["ButtonTask"]


class ButtonTask(PickAndPlaceTask):
    """A 4 x 4 cm button on a 10 x 10 cm plate at the table centre (fixed, not observed).

    The object waits out of reach at the robot's ``workspace.parking`` position. The first time any robot
    geom touches the button, the object is placed at the episode's start pose and the task becomes a
    normal Pick & Place. ``info["button_pressed"]`` tells whether that happened.

    Args:
        obj: The object (default 5 cm cube).
        button_pos: Table-frame xy of the button centre.

    Example:
        >>> import gymnasium as gym
        >>> import tbc.envs
        >>> env = gym.make("tbc/FetchPickAndPlaceButton-v0")
        >>> _ = env.reset(seed=0)
        >>> env.unwrapped.task.pressed
        False
    """

    name = "PickAndPlaceButton"
    plate_half = 0.05
    button_half = 0.02
    plate_height = 0.004
    button_height = 0.006

    def __init__(self, obj=None, button_pos: tuple[float, float] = (0.0, 0.0)) -> None:
        super().__init__(obj)
        self.button_pos = np.asarray(button_pos, dtype=np.float64)
        self.pressed = False

    def add_to_spec(self, spec: mujoco.MjSpec, robot: Robot) -> None:
        super().add_to_spec(spec, robot)
        base = robot.to_world([*self.button_pos, 0.0])
        spec.worldbody.add_geom(
            name="button_plate",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=base + [0, 0, self.plate_height / 2],
            size=[self.plate_half, self.plate_half, self.plate_height / 2],
            rgba=[0.6, 0.6, 0.6, 1],
        )
        spec.worldbody.add_geom(
            name="button",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=base + [0, 0, self.plate_height + self.button_height / 2],
            size=[self.button_half, self.button_half, self.button_height / 2],
            rgba=[0.8, 0.1, 0.1, 1],
        )

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData, robot: Robot) -> None:
        super().bind(model, data, robot)
        self._button_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "button")
        self._robot_geoms = robot.robot_geom_mask(model)

    def _start_allowed(self, xy: np.ndarray) -> bool:
        keep_out = self.plate_half + self.obj.half_size + 0.01
        return bool(np.any(np.abs(xy - self.button_pos) > keep_out))

    def validate_spec(self, spec: TaskSpec, robot: Robot) -> None:
        super().validate_spec(spec, robot)
        if not self._start_allowed(spec.object_pos[:2]):
            raise ValueError(
                f"TaskSpec.object_pos {spec.object_pos[:2].tolist()} lies on the button plate: keep |dx| or |dy| "
                f"> {self.plate_half + self.obj.half_size + 0.01:.3f} m from {self.button_pos.tolist()}"
            )

    def apply_spec(self, model: mujoco.MjModel, data: mujoco.MjData, spec: TaskSpec) -> None:
        super().apply_spec(model, data, spec)
        self.pressed = False
        self.place_object(data, np.asarray(self._robot.workspace.parking), spec.object_quat)
        model.geom_rgba[self._button_geom] = [0.8, 0.1, 0.1, 1]

    def button_touched(self, data: mujoco.MjData) -> bool:
        """Whether a robot geom is in contact with the button now."""
        n = data.ncon
        if n == 0:
            return False
        g1 = data.contact.geom1[:n]
        g2 = data.contact.geom2[:n]
        b = self._button_geom
        other = np.concatenate([g2[g1 == b], g1[g2 == b]])
        return bool(other.size and self._robot_geoms[other].any())

    def start_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Table-frame position and quaternion at which the object appears once the button is pressed."""
        if self.spec is None:
            raise RuntimeError("ButtonTask.start_pose needs a reset env (no task spec applied yet)")
        pos = self.spec.object_pos.copy()
        pos[2] = max(pos[2], self.rest_height())
        return pos, np.asarray(self.spec.object_quat, dtype=np.float64)

    def after_step(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if not self.pressed and self.button_touched(data):
            self.pressed = True
            pos, quat = self.start_pose()
            self.place_object(data, pos, quat)
            model.geom_rgba[self._button_geom] = [0.1, 0.8, 0.1, 1]
            mujoco.mj_forward(model, data)

