"""Pick & Place from a rotating platform: rotate the plate to bring the object within reach."""

from __future__ import annotations

import mujoco
import numpy as np

from tbc.envs.robot import Robot
from tbc.envs.task_spec import TaskSpec
from tbc.envs.tasks.basic import PickAndPlaceTask

__all__ = ["PlatformTask"]


class PlatformTask(PickAndPlaceTask):
    """A 0.6 x 0.1 m plate on a vertical hinge (damping 0.8) with a rimmed pocket at its far end.

    The hinge sits at the plate's centre, ``hinge_pos`` in the table frame; at angle ``a`` the plate points
    along (cos a, sin a). The object starts in the pocket, so its start follows from the angle in
    ``TaskSpec.extra["platform_angle"]`` (default -0.75 rad, which puts the pocket beyond the table corner).

    Args:
        obj: The object (default 5 cm cube).
        hinge_pos: Table-frame xy of the hinge.
        angle_range: Range the initial angle is sampled from (a single value keeps it fixed).

    Example:
        >>> from tbc.envs.tasks import PlatformTask
        >>> task = PlatformTask()
        >>> task.pocket_position(-0.75).round(3).tolist()
        [0.287, -0.374, 0.04]
    """

    name = "PickAndPlacePlatform"
    half_length = 0.3
    half_width = 0.05
    thickness = 0.01
    clearance = 0.005
    rim_height = 0.015
    rim_thickness = 0.005

    def __init__(self, obj=None, hinge_pos=(0.1, -0.2), angle_range=(-0.75, -0.75)) -> None:
        super().__init__(obj)
        self.hinge_pos = np.asarray(hinge_pos, dtype=np.float64)
        lo, hi = angle_range
        if lo > hi:
            raise ValueError(f"angle_range must be (low, high) with low <= high, got {angle_range!r}")
        self.angle_range = (float(lo), float(hi))

    @property
    def pocket_offset(self) -> float:
        """Distance from the hinge to the pocket centre along the plate."""
        return self.half_length - self.obj.half_size - 0.02

    def plate_top(self) -> float:
        return self.clearance + self.thickness

    def pocket_position(self, angle: float) -> np.ndarray:
        """Table-frame centre of the object resting in the pocket at a plate angle."""
        d = self.pocket_offset
        xy = self.hinge_pos + d * np.array([np.cos(angle), np.sin(angle)])
        return np.array([xy[0], xy[1], self.plate_top() + self.obj.half_size])

    def add_to_spec(self, spec: mujoco.MjSpec, robot: Robot) -> None:
        super().add_to_spec(spec, robot)
        z = self.clearance + self.thickness / 2
        body = spec.worldbody.add_body(name="platform", pos=robot.to_world([*self.hinge_pos, z]))
        body.add_joint(
            name="platform:hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1], damping=0.8,
            range=[-np.pi, np.pi], limited=mujoco.mjtLimited.mjLIMITED_FALSE,
        )
        box = mujoco.mjtGeom.mjGEOM_BOX
        body.add_geom(
            name="platform_plate", type=box, size=[self.half_length, self.half_width, self.thickness / 2],
            mass=0.5, rgba=[0.55, 0.4, 0.25, 1],
        )
        d, w = self.pocket_offset, self.obj.half_size + 0.015
        zr = self.thickness / 2 + self.rim_height / 2
        t, h = self.rim_thickness / 2, self.rim_height / 2
        for name, pos, size in (
            ("rim_far", [d + w, 0, zr], [t, w + 2 * t, h]),
            ("rim_near", [d - w, 0, zr], [t, w + 2 * t, h]),
            ("rim_left", [d, w, zr], [w, t, h]),
            ("rim_right", [d, -w, zr], [w, t, h]),
        ):
            body.add_geom(name=f"platform_{name}", type=box, pos=pos, size=size, mass=0.02, rgba=[0.4, 0.3, 0.2, 1])
        spec.add_exclude(bodyname1="platform", bodyname2="table0")

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData, robot: Robot) -> None:
        super().bind(model, data, robot)
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "platform:hinge")
        self._hinge_qpos = int(model.jnt_qposadr[j])
        self._hinge_qvel = int(model.jnt_dofadr[j])

    def sample_start(self, rng: np.random.Generator, robot: Robot):
        angle = float(rng.uniform(*self.angle_range)) if self.angle_range[0] < self.angle_range[1] else self.angle_range[0]
        return self.pocket_position(angle), {"platform_angle": angle}

    def validate_spec(self, spec: TaskSpec, robot: Robot) -> None:
        if "platform_angle" not in spec.extra:
            raise ValueError("TaskSpec.extra['platform_angle'] is required for the platform task (radians)")
        angle = spec.extra["platform_angle"]
        expected = self.pocket_position(angle)
        if np.linalg.norm(spec.object_pos[:2] - expected[:2]) > 1e-3:
            raise ValueError(
                f"TaskSpec.object_pos {spec.object_pos.tolist()} is not in the pocket for platform_angle={angle:.3f}: "
                f"expected {expected.round(4).tolist()}"
            )
        ws = robot.workspace
        if not ws.contains(spec.goal):
            raise ValueError(
                f"TaskSpec.goal {np.round(spec.goal, 4).tolist()} is out of reach of {robot.name}: "
                f"allowed box {list(ws.reach_low)} .. {list(ws.reach_high)} (table frame)"
            )

    def apply_spec(self, model: mujoco.MjModel, data: mujoco.MjData, spec: TaskSpec) -> None:
        self.spec = spec
        angle = spec.extra["platform_angle"]
        data.qpos[self._hinge_qpos] = angle
        data.qvel[self._hinge_qvel] = 0.0
        self.place_object(data, self.pocket_position(angle) + [0, 0, 0.001], spec.object_quat)
        model.site_pos[self.target_site] = self._robot.to_world(spec.goal)

    def platform_angle(self, data: mujoco.MjData) -> float:
        """Current plate angle (radians)."""
        return float(data.qpos[self._hinge_qpos])
