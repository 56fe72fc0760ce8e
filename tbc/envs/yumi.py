"""ABB YuMi on the shared task layer: the constrained student (4-D Cartesian) and full joint control (16-D).

Both robots use the scene of :func:`tbc.envs.yumi_model.build_yumi_spec` (table top centred at the world
origin, so the table frame *is* the world frame) with one change: the 14 arm servos become
**integrated-velocity position servos** (MuJoCo ``intvelocity``: the servo's position target is an
activation that integrates the control). Each env step (0.04 s, 20 physics steps of 0.002 s) sets the
control to ``(q_target - q_cmd) / dt``, so the joint position target moves on a straight ramp from the
previous target ``q_cmd`` to the new one during the step, like the trajectory interpolator of a real
robot controller, instead of jumping once per step. The control range is the real YuMi's joint speed
limits (:data:`~tbc.envs.yumi_model.JOINT_MAX_SPEED`), the activation range the joint limits; stiffness,
damping, torque limits and gravity compensation are those of the model. The table body is renamed
``table0`` (the name the platform task excludes plate-table contacts by). Both robots reset to
:data:`YUMI_REST_QPOS`.

The constrained YuMi's fingers are **rigid** parts of its grippers at :data:`FINGER_HOLD` (joints and servos
removed): it only squeezes objects between its two grippers, and friction along the finger slide axis
(world x) would otherwise back-drive the fingers' 20 N servos, so a squeezed box slid off when dragged
along x (the real gripper's lead screw is not back-drivable). The full YuMi keeps its finger servos.

:class:`YumiConstrainedRobot` (``"YumiConstrained"``) turns its 4-D Cartesian command into joint targets
with differential IK (:class:`~tbc.controllers.diff_ik.DifferentialIK`, fixed gripper orientations
:data:`~tbc.controllers.diff_ik.CONSTRAINED_QUAT`). The IK runs once per step, two damped-least-squares
iterations on the *commanded* configuration ``q_cmd`` (the servos' targets, not the measured joints), so
the commanded Cartesian path is kinematically consistent and the servo lag does not feed back into the
command. :class:`YumiRobot` (``"Yumi"``) takes joint-target deltas directly.

Example:
    >>> import gymnasium as gym
    >>> import tbc.envs
    >>> env = gym.make("tbc/YumiConstrainedPickAndPlace-v0")
    >>> obs, _ = env.reset(seed=0)
    >>> obs["observation"].shape, env.action_space.shape
    ((33,), (4,))
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from tbc.controllers.diff_ik import GAP_RANGE, constrained_gripper_targets, make_yumi_ik
from tbc.envs.robot import ObjectState, Robot
from tbc.envs.task_spec import Workspace
from tbc.envs.yumi_model import (
    ARM_ACTUATORS,
    ARM_JOINTS,
    ARMS,
    FINGER_ACTUATORS,
    FINGER_JOINTS,
    FINGER_RANGE,
    FLOOR_Z,
    GRIPPER_SITES,
    JOINT_MAX_SPEED,
    TABLE_SIZE,
    build_yumi_spec,
)

__all__ = ["FINGER_HOLD", "YUMI_REST_QPOS", "YUMI_WORKSPACE", "YumiConstrainedRobot", "YumiRobot"]

YUMI_WORKSPACE = Workspace(
    center=(0.0, 0.0),
    object_range=0.12,
    min_object_distance=0.0,
    goal_range=(0.12, 0.12),
    goal_height=(0.025, 0.225),  # lifted goal centres at z in [0.05, 0.25]
    reach_low=(-0.15, -0.15, 0.0),
    reach_high=(0.15, 0.15, 0.3),
    parking=(0.6, 0.0, FLOOR_Z + 0.026),  # on the floor in front of the table, out of reach
)
"""Task sampling and validation region of both YuMi robots (table frame = world frame)."""

YUMI_REST_QPOS: dict[str, tuple[float, ...]] = {
    "l": (-1.6466, -1.7673, 0.9148, 0.6455, -4.0473, 1.7002, 2.4552),
    "r": (1.6431, -1.768, -0.9145, 0.6457, 4.0468, 1.7009, 0.686),
}
"""Reset posture of both YuMi robots and nullspace rest of the constrained IK (joint order of
:data:`~tbc.envs.yumi_model.ARM_JOINTS`, mirror images of each other): grippers at (0.05, +-0.06, 0.12) with
the :data:`~tbc.controllers.diff_ik.CONSTRAINED_QUAT` orientations, elbows out (y = +-0.28), wrists on the
outer side, wrist joint 5 bent (1.7 rad, far from the wrist singularity). Found by a search over IK
solutions: from it the per-step IK reaches 87-89 of 90 gripper targets per arm spread over x in
[-0.14, 0.14], y in [-0.12, 0.24] (own side outward), z in [0.02, 0.28], against 81-83 from
:data:`~tbc.controllers.diff_ik.CONSTRAINED_REST_QPOS`, whose wrist is near-singular (joint 5 at 0.18 rad:
1 m/s of gripper motion there needs up to 10 rad/s on the wrist)."""

FINGER_HOLD = 0.005
"""Finger position [m] the constrained YuMi holds (both pads of a gripper land on a 5 cm box face)."""


class _YumiBase(Robot):
    """What both YuMi robots share: scene, servo conversion, ids, rest pose, object observation."""

    n_substeps = 20
    rigid_fingers = False
    table_top_center = np.zeros(3)
    table_half_size = (TABLE_SIZE[0] / 2, TABLE_SIZE[1] / 2)
    max_episode_steps = 50
    long_episode_steps = 80
    object_half_size = 0.025
    object_mass = 2.0
    object_friction = (1.0, 0.005, 0.0001)

    joint_speed_scale = 1.0

    def _set_speed_scale(self, joint_speed_scale: float) -> None:
        if not joint_speed_scale > 0:
            raise ValueError(f"joint_speed_scale must be > 0, got {joint_speed_scale!r}")
        self.joint_speed_scale = float(joint_speed_scale)

    def _speed_limits(self) -> np.ndarray:
        return self.joint_speed_scale * np.asarray(JOINT_MAX_SPEED)

    @property
    def workspace(self) -> Workspace:
        return YUMI_WORKSPACE

    def build_spec(self) -> mujoco.MjSpec:
        spec = build_yumi_spec()
        spec.body("table").name = "table0"  # the platform task excludes plate-table contacts by this name
        for arm in ARMS:
            for name, vmax in zip(ARM_ACTUATORS[arm], self._speed_limits(), strict=True):
                act = spec.actuator(name)
                kp = float(act.gainprm[0])
                act.set_to_intvelocity(kp=kp, dampratio=1.0, inheritrange=True)
                act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
                act.ctrlrange = (-vmax, vmax)
        if self.rigid_fingers:  # fingers become fixed parts of the gripper at FINGER_HOLD
            for arm in ARMS:
                for name in FINGER_ACTUATORS[arm]:
                    spec.delete(spec.actuator(name))
                for name in FINGER_JOINTS[arm]:
                    joint = spec.joint(name)
                    body = joint.parent
                    body.pos = np.asarray(body.pos) + FINGER_HOLD * np.asarray(joint.axis)
                    spec.delete(joint)
        return spec

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        jid = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
        aid = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n)  # noqa: E731
        arm_j = [jid(n) for a in ARMS for n in ARM_JOINTS[a]]
        fin_j = [] if self.rigid_fingers else [jid(n) for a in ARMS for n in FINGER_JOINTS[a]]
        if min(arm_j + fin_j) < 0:
            raise RuntimeError("the compiled model lacks YuMi's joints: build it with the robot's build_spec()")
        self._arm_qpos = model.jnt_qposadr[arm_j].copy()
        self._arm_qvel = model.jnt_dofadr[arm_j].copy()
        self._arm_act = np.array([aid(n) for a in ARMS for n in ARM_ACTUATORS[a]])
        self._arm_actadr = model.actuator_actadr[self._arm_act].copy()
        self._fin_qpos = model.jnt_qposadr[fin_j].copy()
        self._fin_qvel = model.jnt_dofadr[fin_j].copy()
        self._fin_act = np.array([aid(n) for a in ARMS for n in FINGER_ACTUATORS[a]] if fin_j else [], dtype=int)
        self._sites = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, GRIPPER_SITES[a]) for a in ARMS])
        self._base_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "yumi_body")
        self._lo = model.jnt_range[arm_j, 0].copy()
        self._hi = model.jnt_range[arm_j, 1].copy()
        self._vmax = np.tile(self._speed_limits(), 2)
        self._dt = self.n_substeps * model.opt.timestep
        self._vel6 = np.zeros(6)
        # rest pose: the constrained posture (grippers pointing down at (0.05, +-0.06, 0.12)), fingers held
        rest = np.concatenate([YUMI_REST_QPOS[a] for a in ARMS])
        data.qpos[self._arm_qpos] = rest
        data.qvel[self._arm_qvel] = 0.0
        data.act[self._arm_actadr] = rest
        data.ctrl[self._arm_act] = 0.0
        data.qpos[self._fin_qpos] = FINGER_HOLD
        data.ctrl[self._fin_act] = FINGER_HOLD
        mujoco.mj_forward(model, data)
        self.rest_sites = data.site_xpos[self._sites].copy()

    def on_reset(self, model: mujoco.MjModel, data: mujoco.MjData, task: Any, rng: np.random.Generator) -> bool:
        """Per-episode reset hook (called by :class:`~tbc.envs.ManipulationEnv` after the task is placed).

        Returns whether the simulation state changed (it does not: only the robot's own commands reset).
        """
        return False

    # -- helpers -----------------------------------------------------------------------------
    def joint_command(self, data: mujoco.MjData) -> np.ndarray:
        """The servos' current joint position targets ``q_cmd`` (14, left arm first).

        Example:
            >>> import gymnasium as gym
            >>> import tbc.envs
            >>> u = gym.make("tbc/YumiPush-v0").unwrapped
            >>> _ = u.reset(seed=0)
            >>> u.robot.joint_command(u.data).shape
            (14,)
        """
        return data.act[self._arm_actadr].copy()

    def _ramp_to(self, data: mujoco.MjData, q_target: np.ndarray) -> None:
        """Write controls that move the joint targets from ``q_cmd`` to ``q_target`` during one step.

        The step is scaled per arm (direction kept) so that no joint exceeds its speed limit; a non-finite
        target keeps the current one.
        """
        q_cmd = data.act[self._arm_actadr]
        dq = np.clip(q_target, self._lo, self._hi) - q_cmd
        if not np.all(np.isfinite(dq)):
            data.ctrl[self._arm_act] = 0.0
            return
        vel = dq / self._dt
        for arm in (slice(0, 7), slice(7, 14)):
            ratio = float(np.max(np.abs(vel[arm]) / self._vmax[arm]))
            if ratio > 1.0:
                vel[arm] /= ratio
        data.ctrl[self._arm_act] = vel

    def gripper_centres(self, data: mujoco.MjData) -> np.ndarray:
        """World positions of the left and right gripper centres, shape (2, 3).

        Example:
            >>> import gymnasium as gym
            >>> import tbc.envs
            >>> u = gym.make("tbc/YumiConstrainedPush-v0").unwrapped
            >>> _ = u.reset(seed=0)
            >>> u.robot.gripper_centres(u.data).round(2).tolist()
            [[0.05, 0.06, 0.12], [0.05, -0.06, 0.12]]
        """
        return data.site_xpos[self._sites].copy()

    def grip_pos(self, data: mujoco.MjData) -> np.ndarray:
        return data.site_xpos[self._sites].mean(axis=0)

    def _site_vel(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        out = np.empty((2, 3))
        for i, sid in enumerate(self._sites):
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, int(sid), self._vel6, 0)
            out[i] = self._vel6[3:]
        return out

    def _object_part(self, grasp: np.ndarray, grasp_vel: np.ndarray, obj: ObjectState) -> list[np.ndarray]:
        dt = self._dt
        return [obj.pos, obj.euler, obj.pos - grasp, (obj.velp - grasp_vel) * dt, obj.velr * dt]

    def robot_geom_mask(self, model: mujoco.MjModel) -> np.ndarray:
        return self.subtree_geom_mask(model, self._base_body)


class YumiConstrainedRobot(_YumiBase):
    """The constrained YuMi: grasp-centre displacement and gripper distance, realised by differential IK.

    Action (4-D, [-1, 1]):
        ``a[0]`` gap between the two gripper centres, linearly [-1, 1] -> :data:`GAP_RANGE` [0.05, 0.20] m
        (absolute; the commanded gap moves by at most ``max_gap_step`` per step); ``a[1:4]`` displacement
        of the commanded grasp centre (mean of the two gripper centres) by ``a * pos_scale`` m per step.
        The commanded grasp centre is kept internally (reset to the rest grasp centre each episode) and
        clipped to the box ``command_low .. command_high``; ``target_clipped`` tells whether the last
        step's target was clipped (the env's ``info`` does not carry it; read ``env.unwrapped.robot``).
        The grippers keep the fixed orientations of :data:`~tbc.controllers.diff_ik.CONSTRAINED_QUAT`
        (pointing down, side by side along world y, tilted 20 deg inward) and the fingers are rigid at
        :data:`FINGER_HOLD`: objects are grasped by squeezing them between the two grippers (pads touch
        a 5 cm box at a gap of about 0.067 m; the minimum 0.05 squeezes it; a squeezed 2 kg box is
        carried at full speed with a few mm of slip, but drag it over the table along x and it tilts out,
        so lift it first).

    With ``pos_scale`` 0.05 m per 0.04 s step a full command is 1.25 m/s per axis (the real YuMi's TCP
    limit is 1.5 m/s). Joint speeds are limited to the real robot's; with the fixed orientations they
    allow about 0.6-1 m/s depending on direction and place, so a full command lags for a few steps and
    then catches up (the commanded target integrates): at ``|a| <= 0.5`` (0.625 m/s) the grasp centre
    moves the nominal distance per step within 5 % after one step of acceleration. Reach: targets in the
    box are tracked within a few mm at any gap, except close to the body and high (x < -0.1 and z > 0.2:
    the upper arm meets the forearm, 1-4 cm error).

    Observation (33-D, world = table frame; velocities are **multiplied by dt** = 0.04 s, i.e. metres per
    step, as in Fetch):

    ======  ==========================================================
    0:3     grasp centre (mean of the two gripper centres)
    3:6     grasp-centre velocity x dt
    6:9     left gripper centre (+y side)
    9:12    right gripper centre
    12:15   left gripper-centre velocity x dt
    15:18   right gripper-centre velocity x dt
    18:21   object position
    21:24   object orientation (xyz Euler angles)
    24:27   object position - grasp centre
    27:30   object velocity relative to the grasp centre x dt
    30:33   object angular velocity (world frame) x dt
    ======  ==========================================================

    Args:
        pos_scale: Metres of grasp-centre command per unit action and step.
        max_gap_step: Largest change of the commanded gap per step [m].
        ik_iterations: DLS iterations per step (on the commanded configuration).
        joint_speed_scale: Multiple of the real joint speed limits the servos' targets may move at (2.0
            lets full commands move the nominal 5 cm per step everywhere, beyond what the real robot can).

    Example:
        >>> import gymnasium as gym
        >>> import numpy as np
        >>> import tbc.envs
        >>> env = gym.make("tbc/YumiConstrainedPush-v0")
        >>> obs, _ = env.reset(seed=0)
        >>> for _ in range(4):
        ...     obs, *_ = env.step(np.array([0.0, 0.5, 0.0, 0.0]))  # +x at 2.5 cm per step
        >>> bool(0.07 < obs["observation"][0] < 0.16)
        True
    """

    name = "YumiConstrained"
    rigid_fingers = True
    action_dim = 4
    observation_dim = 33
    object_offset = (24, 27)
    command_low = np.array([-0.15, -0.18, 0.015])
    """Lower corner of the commanded grasp-centre box (table frame)."""
    command_high = np.array([0.20, 0.18, 0.30])
    """Upper corner of the commanded grasp-centre box (table frame)."""

    def __init__(
        self, pos_scale: float = 0.05, max_gap_step: float = 0.05, ik_iterations: int = 2, joint_speed_scale: float = 1.0
    ) -> None:
        self._set_speed_scale(joint_speed_scale)
        if not pos_scale > 0:
            raise ValueError(f"pos_scale must be > 0, got {pos_scale!r}")
        if not max_gap_step > 0:
            raise ValueError(f"max_gap_step must be > 0, got {max_gap_step!r}")
        if isinstance(ik_iterations, bool) or not isinstance(ik_iterations, int) or ik_iterations < 1:
            raise ValueError(f"ik_iterations must be a positive int, got {ik_iterations!r}")
        self.pos_scale = float(pos_scale)
        self.max_gap_step = float(max_gap_step)
        self.ik_iterations = ik_iterations
        self.target_clipped = False

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        super().bind(model, data)
        self._ik = make_yumi_ik(model, rest_qpos=YUMI_REST_QPOS, max_pos_step=0.05, max_rot_step=0.2)
        self._cmd_data = mujoco.MjData(model)
        self.rest_centre = self.rest_sites.mean(axis=0)
        self.rest_gap = float(np.linalg.norm(self.rest_sites[0] - self.rest_sites[1]))
        self._reset_command()

    def _reset_command(self) -> None:
        self.target = self.to_table(self.rest_centre).copy()
        self.gap = self.rest_gap
        self.target_clipped = False

    def on_reset(self, model: mujoco.MjModel, data: mujoco.MjData, task: Any, rng: np.random.Generator) -> bool:
        """Reset the commanded grasp centre and gap to the rest pose (the joints are reset by the env)."""
        self._reset_command()
        return False

    @staticmethod
    def gap_to_action(gap: float) -> float:
        """The ``a[0]`` that commands a gripper distance (inverse of the gap mapping, clipped to [-1, 1]).

        Example:
            >>> from tbc.envs.yumi import YumiConstrainedRobot
            >>> YumiConstrainedRobot.gap_to_action(0.2), YumiConstrainedRobot.gap_to_action(0.05)
            (1.0, -1.0)
        """
        lo, hi = GAP_RANGE
        return float(np.clip(2.0 * (gap - lo) / (hi - lo) - 1.0, -1.0, 1.0))

    def apply_action(self, model: mujoco.MjModel, data: mujoco.MjData, action: np.ndarray) -> None:
        lo, hi = GAP_RANGE
        gap_cmd = lo + 0.5 * (float(action[0]) + 1.0) * (hi - lo)
        self.gap += float(np.clip(gap_cmd - self.gap, -self.max_gap_step, self.max_gap_step))
        raw = self.target + np.asarray(action[1:4], dtype=np.float64) * self.pos_scale
        target = np.clip(raw, self.command_low, self.command_high)
        self.target_clipped = bool(np.any(target != raw))
        self.target = target
        left, right = constrained_gripper_targets(self.to_world(target), self.gap)
        cmd = self._cmd_data
        cmd.qpos[self._arm_qpos] = data.act[self._arm_actadr]
        if self.ik_iterations == 1:  # one step from cmd's own kinematics (more iterations recompute them)
            mujoco.mj_kinematics(model, cmd)
            mujoco.mj_comPos(model, cmd)
        q = self._ik.solve(cmd, np.stack([left, right]), iterations=self.ik_iterations)
        self._ramp_to(data, q.reshape(-1))

    def observe(self, model: mujoco.MjModel, data: mujoco.MjData, obj: ObjectState) -> np.ndarray:
        dt = self._dt
        sites = data.site_xpos[self._sites]
        vel = self._site_vel(model, data)
        grasp, grasp_vel = sites.mean(axis=0), vel.mean(axis=0)
        return np.concatenate(
            [grasp, grasp_vel * dt, sites[0], sites[1], vel[0] * dt, vel[1] * dt,
             *self._object_part(grasp, grasp_vel, obj)]
        )


class YumiRobot(_YumiBase):
    """YuMi under full joint control: 14 arm joint-target deltas and one gripper command per arm.

    Action (16-D, [-1, 1]):
        ``a[0:14]`` arm joint-target deltas (left arm joints 1, 2, 7, 3, 4, 5, 6, then the right arm) of
        ``a * joint_step`` rad per step (default 0.05 rad per 0.04 s = 1.25 rad/s, below every joint's
        speed limit), added to the current targets, which stay within ``max_lead`` rad of the measured
        joints (no wind-up when blocked) and within the joint limits; ``a[14]``, ``a[15]`` left / right
        gripper: absolute finger position ``0.01 * (1 - a)`` m for both fingers of that gripper
        (+1 open, -1 closed at 0.02 m; 0.5 is the constrained YuMi's hold position 0.005 m).

    Observation (53-D, world = table frame; velocities x dt = 0.04 s):

    ======  ==========================================================
    0:14    arm joint angles (left 1, 2, 7, 3, 4, 5, 6, then right)
    14:28   arm joint velocities x dt (rad per step)
    28:32   finger positions (left, left mirror, right, right mirror) [m]
    32:35   left gripper centre
    35:38   right gripper centre
    38:41   object position
    41:44   object orientation (xyz Euler angles)
    44:47   object position - grasp centre (mean of the gripper centres)
    47:50   object velocity relative to the grasp centre x dt
    50:53   object angular velocity (world frame) x dt
    ======  ==========================================================

    Args:
        joint_step: Radians of joint-target change per unit action and step.
        max_lead: Largest distance [rad] of a joint target ahead of the measured joint.
        joint_speed_scale: Multiple of the real joint speed limits the servos' targets may move at.

    Example:
        >>> import gymnasium as gym
        >>> import tbc.envs
        >>> env = gym.make("tbc/YumiPickAndPlace-v0")
        >>> obs, _ = env.reset(seed=0)
        >>> obs["observation"].shape, env.action_space.shape
        ((53,), (16,))
    """

    name = "Yumi"
    action_dim = 16
    observation_dim = 53
    object_offset = (44, 47)

    def __init__(self, joint_step: float = 0.05, max_lead: float = 0.15, joint_speed_scale: float = 1.0) -> None:
        self._set_speed_scale(joint_speed_scale)
        if not joint_step > 0:
            raise ValueError(f"joint_step must be > 0, got {joint_step!r}")
        if not max_lead > 0:
            raise ValueError(f"max_lead must be > 0, got {max_lead!r}")
        self.joint_step = float(joint_step)
        self.max_lead = float(max_lead)

    def apply_action(self, model: mujoco.MjModel, data: mujoco.MjData, action: np.ndarray) -> None:
        q = data.qpos[self._arm_qpos]
        target = data.act[self._arm_actadr] + np.asarray(action[:14], dtype=np.float64) * self.joint_step
        self._ramp_to(data, np.clip(target, q - self.max_lead, q + self.max_lead))
        fingers = 0.5 * (FINGER_RANGE[1] - FINGER_RANGE[0]) * (1.0 - np.asarray(action[14:16], dtype=np.float64))
        data.ctrl[self._fin_act] = np.repeat(fingers + FINGER_RANGE[0], 2)

    def observe(self, model: mujoco.MjModel, data: mujoco.MjData, obj: ObjectState) -> np.ndarray:
        dt = self._dt
        sites = data.site_xpos[self._sites]
        grasp, grasp_vel = sites.mean(axis=0), self._site_vel(model, data).mean(axis=0)
        return np.concatenate(
            [data.qpos[self._arm_qpos], data.qvel[self._arm_qvel] * dt, data.qpos[self._fin_qpos],
             sites[0], sites[1], *self._object_part(grasp, grasp_vel, obj)]
        )
