"""Fetch: one 7-DoF arm with a parallel gripper, end-effector position control through a mocap weld.

The scene is built from gymnasium-robotics' own Fetch assets (``fetch/pick_and_place.xml``) with
:class:`mujoco.MjSpec`; the task's object and target are removed so that a
:class:`~tbc.envs.tasks.Task` can add its own. Actuation, observation layout (25-D) and the rest pose
follow gymnasium-robotics' ``FetchPush``/``FetchPickAndPlace``.
"""

from __future__ import annotations

from importlib import resources

import mujoco
import numpy as np

from tbc.envs.robot import ObjectState, Robot
from tbc.envs.task_spec import Workspace

__all__ = ["FetchRobot"]

_INITIAL_QPOS = {"robot0:slide0": 0.405, "robot0:slide1": 0.48, "robot0:slide2": 0.0}
_FINGERS = ("robot0:l_gripper_finger_joint", "robot0:r_gripper_finger_joint")


def fetch_asset_path() -> str:
    """Path of gymnasium-robotics' Fetch pick-and-place scene (the source of the robot model)."""
    root = resources.files("gymnasium_robotics") / "envs" / "assets" / "fetch" / "pick_and_place.xml"
    return str(root)


class FetchRobot(Robot):
    """The Fetch arm of gymnasium-robotics as a tbc :class:`~tbc.envs.robot.Robot`.

    Action (4-D, [-1, 1]): gripper xyz displacement x ``pos_scale`` m, finger command.
    Observation (25-D): grip pos, object pos, object - grip, fingers, object euler, object velocity
    relative to the gripper x dt, object angular velocity x dt, gripper velocity x dt, finger velocity x dt.

    Args:
        pos_scale: Metres of mocap displacement per unit action (gymnasium-robotics uses 0.05).
        start_height: Height of the gripper's start above the pushing start [m]: ``None`` for the task's
            default (0.2 for grasping tasks, 0 for Push, as gymnasium-robotics), a number, or a range
            ``(low, high)`` sampled uniformly at every reset (the gripper is driven there after the object
            is placed). A range makes one dataset cover the starts of several target tasks.

    Example:
        >>> import gymnasium as gym
        >>> import tbc.envs  # registers the ids
        >>> env = gym.make("tbc/FetchPush-v0")
        >>> obs, info = env.reset(seed=0)
        >>> obs["observation"].shape
        (25,)
    """

    name = "Fetch"
    n_substeps = 20
    table_top_center = np.array([1.3, 0.75, 0.4])
    table_half_size = (0.25, 0.35)
    action_dim = 4
    observation_dim = 25
    object_offset = (6, 9)
    max_episode_steps = 50

    def __init__(self, pos_scale: float = 0.05, start_height: float | tuple[float, float] | None = None) -> None:
        if not pos_scale > 0:
            raise ValueError(f"pos_scale must be > 0, got {pos_scale!r}")
        self.pos_scale = float(pos_scale)
        self.start_range: tuple[float, float] | None = None
        if start_height is not None:
            lo, hi = (start_height, start_height) if isinstance(start_height, (int, float)) else tuple(start_height)
            if isinstance(lo, bool) or not (0.0 <= float(lo) <= float(hi) <= 0.3):
                raise ValueError(f"start_height must be a number or (low, high) with 0 <= low <= high <= 0.3, "
                                 f"got {start_height!r}")
            self.start_range = (float(lo), float(hi))
        self.block_gripper = False
        self.gripper_extra_height = 0.2 if self.start_range is None else self.start_range[0]
        self._workspace: Workspace | None = None

    def configure(self, *, grasping: bool) -> None:
        """Push blocks the fingers and starts low; grasping tasks open the gripper and start 0.2 m up."""
        self.block_gripper = not grasping
        if self.start_range is None:
            self.gripper_extra_height = 0.2 if grasping else 0.0
        else:
            self.gripper_extra_height = self.start_range[0]

    def on_reset(self, model: mujoco.MjModel, data: mujoco.MjData, task, rng: np.random.Generator) -> bool:
        if self.start_range is None or self.start_range[0] == self.start_range[1]:
            return False
        lift = float(rng.uniform(*self.start_range)) - self.start_range[0]
        data.mocap_pos[0] = self.initial_grip_pos + np.array([0.0, 0.0, lift]) + self._mocap_offset
        for _ in range(10):
            mujoco.mj_step(model, data, nstep=self.n_substeps)
            if self.block_gripper:
                data.qpos[self._finger_qpos] = 0.0
        data.qvel[:] = 0.0
        return True

    @property
    def workspace(self) -> Workspace:
        if self._workspace is None:
            raise RuntimeError("FetchRobot.workspace is known once the robot is bound to a model")
        return self._workspace

    def build_spec(self) -> mujoco.MjSpec:
        spec = mujoco.MjSpec.from_file(fetch_asset_path())
        spec.delete(spec.body("object0"))
        spec.delete(spec.site("target0"))
        return spec

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        jid = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
        self._grip_site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "robot0:grip")
        self._gripper_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "robot0:gripper_link")
        self._base_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "robot0:base_link")
        self._finger_qpos = np.array([model.jnt_qposadr[jid(n)] for n in _FINGERS])
        self._finger_qvel = np.array([model.jnt_dofadr[jid(n)] for n in _FINGERS])
        self._finger_act = np.array(
            [i for i in range(model.nu) if model.actuator_trnid[i, 0] in {jid(n) for n in _FINGERS}]
        )
        self._dt = self.n_substeps * model.opt.timestep
        self._vel6 = np.zeros(6)
        for name, value in _INITIAL_QPOS.items():
            data.qpos[model.jnt_qposadr[jid(name)]] = value
        # Mocap weld relative pose to identity, then drive the gripper to its rest pose.
        for i in range(model.neq):
            if model.eq_type[i] == mujoco.mjtEq.mjEQ_WELD:
                model.eq_data[i, :7] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
        mujoco.mj_forward(model, data)
        target = np.array([-0.498, 0.005, -0.431 + self.gripper_extra_height]) + data.site_xpos[self._grip_site]
        data.mocap_pos[0] = target
        data.mocap_quat[0] = [1.0, 0.0, 1.0, 0.0]
        for _ in range(10):
            mujoco.mj_step(model, data, nstep=self.n_substeps)
        self.initial_grip_pos = data.site_xpos[self._grip_site].copy()
        self._mocap_offset = data.mocap_pos[0] - self.initial_grip_pos
        c = self.to_table(self.initial_grip_pos)
        self._workspace = Workspace(
            center=(float(c[0]), float(c[1])),
            object_range=0.15,
            min_object_distance=0.10,
            goal_range=(0.15, 0.15),
            goal_height=(0.0, 0.45),
            reach_low=(-0.25, -0.35, 0.0),
            reach_high=(0.25, 0.35, 0.5),
            parking=(0.3, 0.5, -0.375),
        )

    def apply_action(self, model: mujoco.MjModel, data: mujoco.MjData, action: np.ndarray) -> None:
        g = 0.0 if self.block_gripper else float(action[3])
        for a, q in zip(self._finger_act, self._finger_qpos, strict=True):
            data.ctrl[a] = data.qpos[q] + g
        # Re-centre the mocap on the gripper, then displace it (as gymnasium-robotics does).
        data.mocap_pos[0] = data.xpos[self._gripper_body] + action[:3] * self.pos_scale
        data.mocap_quat[0] = data.xquat[self._gripper_body]

    def after_step(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if self.block_gripper:
            data.qpos[self._finger_qpos] = 0.0
            mujoco.mj_forward(model, data)

    def grip_pos(self, data: mujoco.MjData) -> np.ndarray:
        return data.site_xpos[self._grip_site]

    def commanded_displacement(self, action: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(action[:3], dtype=np.float64), -1.0, 1.0) * self.pos_scale

    def finger_opening(self, data: mujoco.MjData) -> float:
        """Sum of the two finger slides (each finger's distance from the centre), as the 2019 code used."""
        return float(data.qpos[self._finger_qpos].sum())

    def observe(self, model: mujoco.MjModel, data: mujoco.MjData, obj: ObjectState) -> np.ndarray:
        dt = self._dt
        grip = data.site_xpos[self._grip_site]
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, self._grip_site, self._vel6, 0)
        grip_velp = self._vel6[3:] * dt
        return np.concatenate(
            [
                grip,
                obj.pos,
                obj.pos - grip,
                data.qpos[self._finger_qpos],
                obj.euler,
                obj.velp * dt - grip_velp,
                obj.velr * dt,
                grip_velp,
                data.qvel[self._finger_qvel] * dt,
            ]
        )

    def robot_geom_mask(self, model: mujoco.MjModel) -> np.ndarray:
        return self.subtree_geom_mask(model, self._base_body)
