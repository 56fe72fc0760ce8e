"""Shadow Hand: the 24-joint, 20-actuator hand of gymnasium-robotics on a forearm that moves in 3-D.

The scene (:func:`tbc.envs.hand_scene.build_hand_spec`) hangs the hand palm down above Fetch's table,
fingers along world +x. The forearm rides on three world-aligned slide joints driven by force-limited
velocity servos (with a gravity feed-forward on z), so the palm always stays down and the forearm follows
Cartesian commands closely: an action asks for a displacement, which the servo turns into the velocity
that covers it in one env step. The hand's own 20 position actuators are those of
gymnasium-robotics, commanded as absolute targets like ``HandManipulateBlock``.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from gymnasium_robotics.utils.rotations import mat2euler

from tbc.envs.hand_scene import (
    FOREARM_HIGH,
    FOREARM_LOW,
    GRASP_OFFSET,
    HAND_JOINTS,
    SLIDES,
    build_hand_spec,
)
from tbc.envs.robot import ObjectState, Robot
from tbc.envs.task_spec import Workspace

__all__ = ["FINGERTIP_SITES", "GRASP_POSTURE", "SPHERE_GRASP_POSTURE", "HandRobot", "HandTipsRobot"]

#: Actuator targets (rad) of the scripted grasp of the cube; actuators not named stay at 0. The wrist
#: flexes a little, the four fingers bend at the knuckle and curl round the far face, the thumb swings
#: under the palm against the near face. Found by a random search over postures that lift the cube and
#: carry it 0.14 m sideways with the cube centre up to 1 cm off the grasp site in x and y.
GRASP_POSTURE: dict[str, float] = {
    "robot0:A_WRJ0": 0.2,
    **{f"robot0:A_{f}J2": 0.85 for f in ("FF", "MF", "RF", "LF")},
    **{f"robot0:A_{f}J1": 1.55 for f in ("FF", "MF", "RF", "LF")},
    "robot0:A_THJ4": 0.95,
    "robot0:A_THJ3": 1.0,
    "robot0:A_THJ2": -0.05,
    "robot0:A_THJ1": -0.1,
    "robot0:A_THJ0": -1.0,
}
#: The same for the 5 cm sphere (less tolerant: a few mm), held a little further towards the thumb.
SPHERE_GRASP_POSTURE: dict[str, float] = {
    "robot0:A_WRJ0": 0.335,
    "robot0:A_FFJ2": 1.025,
    "robot0:A_MFJ2": 1.118,
    "robot0:A_RFJ2": 1.019,
    "robot0:A_LFJ2": 1.172,
    **{f"robot0:A_{f}J1": 1.185 for f in ("FF", "MF", "RF", "LF")},
    "robot0:A_THJ4": 0.76,
    "robot0:A_THJ3": 1.125,
    "robot0:A_THJ2": -0.18,
    "robot0:A_THJ1": 0.467,
    "robot0:A_THJ0": -0.966,
}
#: The five fingertip sites whose centroid :class:`HandTipsRobot` observes in place of the palm centre.
FINGERTIP_SITES: tuple[str, ...] = tuple(f"robot0:S_{f}tip" for f in ("ff", "mf", "rf", "lf", "th"))
#: Where the object centre goes relative to the grasp site for the scripted grasp (world frame).
_GRASP_SHIFT = {"box": np.zeros(3), "sphere": np.array([-0.002, 0.007, 0.002])}


class HandRobot(Robot):
    """The Shadow Hand on a free forearm as a tbc :class:`~tbc.envs.robot.Robot`.

    Action (23-D, [-1, 1]):
        ``[0:20]`` the hand's 20 actuators (gymnasium-robotics order: WRJ1, WRJ0, FFJ3..FFJ1, MFJ3..MFJ1,
        RFJ3..RFJ1, LFJ4..LFJ1, THJ4..THJ0) as absolute targets, ``ctrl = mean + a * half_range`` of each
        ctrlrange; ``[20:23]`` forearm displacement (x, y, z) x ``pos_scale`` m from its current position,
        the target clipped to the forearm box x in [0.65, 1.75], y in [0.3, 1.2], z in [0.42, 1.0] (world).

    Observation (75-D, world frame, SI units, velocities not scaled by dt):

    ======  =====================================================================
    0:3     forearm position (origin of ``robot0:forearm``)
    3:6     forearm orientation, xyz Euler angles (constant: the palm stays down)
    6:9     forearm linear velocity
    9:12    palm centre (site ``robot0:palm_center``, centre of the palm's front face)
    12:15   object position - palm centre
    15:39   the 24 hand joint angles (``tbc.envs.hand_scene.HAND_JOINTS`` order)
    39:63   the 24 hand joint velocities
    63:66   object position
    66:69   object orientation, xyz Euler angles
    69:72   object linear velocity
    72:75   object angular velocity
    ======  =====================================================================

    The grasp point (:meth:`grip_pos`) is the site ``robot0:grasp``, 5 cm under the palm and 9 cm ahead of
    its centre: with the object centred there (the palm 2 cm above a cube) the grasp posture closes on it;
    the closing fingers draw it about 4 cm back and 2 cm up against the palm, where it is held.

    Forearm speed: with the default ``pos_scale`` of 0.1 m a full action asks for 0.1 m per 0.04 s step
    (2.5 m/s, a fast human reach). From rest the forearm then moves 0.025, 0.073, 0.100, 0.100 ... m in
    successive steps and needs two steps (0.10 m) to stop, because the servo force limit (``force_limit``
    = 150 N on 5 kg, about 3 g) bounds its acceleration; displacements up to about 2 cm per step are
    followed within a few mm. The forearm's underside touches the table when its origin is below
    z = 0.458 m; lower targets (the box allows 0.42) only press it onto the table with ``force_limit``.

    Args:
        pos_scale: Metres of forearm target displacement per unit action.
        grasped_start_fraction: Probability that :meth:`on_reset` starts a grasping-task episode with the
            object already held (a scripted grasp: palm over the object, close, lift).
        kv: Gain (N s/m) of the forearm velocity servos (1000 on the 5 kg hand and forearm: 5 ms lag).
        force_limit: Force limit (N) of each forearm servo beyond the gravity feed-forward.

    Example:
        >>> import gymnasium as gym
        >>> import tbc.envs  # registers the ids
        >>> env = gym.make("tbc/HandPickAndPlace-v0")
        >>> obs, info = env.reset(seed=0)
        >>> obs["observation"].shape, env.action_space.shape
        ((75,), (23,))
    """

    name = "Hand"
    n_substeps = 20
    table_top_center = np.array([1.3, 0.75, 0.4])
    table_half_size = (0.25, 0.35)
    action_dim = 23
    observation_dim = 75
    object_offset = (12, 15)
    max_episode_steps = 100
    long_episode_steps = 200
    object_half_size = 0.03
    object_mass = 0.2
    object_friction = (1.0, 0.95, 0.01)
    #: Table-frame rest position of the grasp point (above the workspace centre).
    rest_grasp = np.array([0.0, 0.0, 0.15])

    def __init__(
        self,
        pos_scale: float = 0.1,
        grasped_start_fraction: float = 0.0,
        kv: float = 1000.0,
        force_limit: float = 150.0,
    ) -> None:
        if not pos_scale > 0:
            raise ValueError(f"pos_scale must be > 0, got {pos_scale!r}")
        if not 0.0 <= grasped_start_fraction <= 1.0:
            raise ValueError(f"grasped_start_fraction must be in [0, 1], got {grasped_start_fraction!r}")
        if not kv > 0 or not force_limit > 0:
            raise ValueError(f"kv and force_limit must be > 0, got kv={kv!r}, force_limit={force_limit!r}")
        self.pos_scale = float(pos_scale)
        self.grasped_start_fraction = float(grasped_start_fraction)
        self.kv, self.force_limit = float(kv), float(force_limit)
        self.rest_forearm = self.to_world(self.rest_grasp) - GRASP_OFFSET
        self.started_grasped = False
        self._workspace = Workspace(
            center=(0.0, 0.0),
            object_range=0.12,
            min_object_distance=0.0,
            goal_range=(0.12, 0.12),
            goal_height=(0.0, 0.25),
            # x >= -0.23: the grasp point is 0.42 m ahead of the forearm, whose x is >= 0.65.
            reach_low=(-0.23, -0.35, 0.0),
            reach_high=(0.25, 0.35, 0.5),
            parking=(0.3, 0.5, -0.375),  # on the floor beside the table, below the forearm's reach
        )

    @property
    def workspace(self) -> Workspace:
        return self._workspace

    def build_spec(self) -> mujoco.MjSpec:
        # The servos' speed range (pos_scale per env step) is set in bind(), once the timestep is known.
        return build_hand_spec(self.rest_forearm, kv=self.kv, force_limit=self.force_limit, friction=self.object_friction)

    # -- binding -----------------------------------------------------------------------------
    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        name2id = mujoco.mj_name2id
        jnt = [name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in (*SLIDES, *HAND_JOINTS)]
        if min(jnt) < 0:
            raise RuntimeError("the compiled model lacks the hand's joints: build it with HandRobot.build_spec()")
        self._slide_qpos = model.jnt_qposadr[jnt[:3]].copy()
        self._slide_qvel = model.jnt_dofadr[jnt[:3]].copy()
        self._hand_qpos = model.jnt_qposadr[jnt[3:]].copy()
        self._hand_qvel = model.jnt_dofadr[jnt[3:]].copy()
        self._forearm_act = np.array([name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n.replace(":", ":A_")) for n in SLIDES])
        self._hand_act = np.setdiff1d(np.arange(model.nu), self._forearm_act)
        if self._hand_act.size != 20:
            raise RuntimeError(f"expected 20 hand actuators, found {self._hand_act.size}")
        self._mount = name2id(model, mujoco.mjtObj.mjOBJ_BODY, "robot0:hand mount")
        self._forearm = name2id(model, mujoco.mjtObj.mjOBJ_BODY, "robot0:forearm")
        self._palm_site = name2id(model, mujoco.mjtObj.mjOBJ_SITE, "robot0:palm_center")
        self._grasp_site = name2id(model, mujoco.mjtObj.mjOBJ_SITE, "robot0:grasp")
        self._dt = self.n_substeps * model.opt.timestep

        # Speed range of the forearm servos; gravity feed-forward on the z servo.
        model.actuator_ctrlrange[self._forearm_act] = [-self.pos_scale / self._dt, self.pos_scale / self._dt]
        mass = float(model.body_subtreemass[self._mount])
        weight = mass * float(np.linalg.norm(model.opt.gravity))
        z = self._forearm_act[2]
        model.actuator_biasprm[z, 0] = weight
        model.actuator_forcerange[z] = [weight - self.force_limit, weight + self.force_limit]

        ranges = model.actuator_ctrlrange[self._hand_act]
        self._ctrl_center = ranges.mean(axis=1)
        self._ctrl_half = (ranges[:, 1] - ranges[:, 0]) / 2.0
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, int(i)) for i in self._hand_act]
        self._open_ctrl = np.clip(0.0, ranges[:, 0], ranges[:, 1])
        self._grasp_ctrl = {
            shape: np.clip([posture.get(n, 0.0) for n in names], ranges[:, 0], ranges[:, 1])
            for shape, posture in (("box", GRASP_POSTURE), ("sphere", SPHERE_GRASP_POSTURE))
        }

        data.qpos[self._slide_qpos] = self.rest_forearm
        data.ctrl[self._hand_act] = self._open_ctrl
        data.ctrl[self._forearm_act] = 0.0
        mujoco.mj_forward(model, data)
        for _ in range(5):  # let the fingers settle under gravity
            mujoco.mj_step(model, data, nstep=self.n_substeps)

    # -- actions -----------------------------------------------------------------------------
    def posture_action(self, posture: str, shape: str = "box") -> np.ndarray:
        """The 20 hand dims of an action holding a named posture: ``"open"`` or ``"grasp"``.

        Args:
            posture: ``"open"`` (all targets 0: fingers straight, thumb in the palm plane) or ``"grasp"``.
            shape: Object shape the grasp is for, ``"box"`` (:data:`GRASP_POSTURE`) or ``"sphere"``.

        Example:
            >>> import gymnasium as gym
            >>> import tbc.envs
            >>> env = gym.make("tbc/HandPush-v0")
            >>> env.unwrapped.robot.posture_action("open").shape
            (20,)
        """
        if posture not in ("open", "grasp"):
            raise ValueError(f"posture must be 'open' or 'grasp', got {posture!r}")
        if shape not in ("box", "sphere"):
            raise ValueError(f"shape must be 'box' or 'sphere', got {shape!r}")
        ctrl = self._open_ctrl if posture == "open" else self._grasp_ctrl[shape]
        return (ctrl - self._ctrl_center) / self._ctrl_half

    def apply_action(self, model: mujoco.MjModel, data: mujoco.MjData, action: np.ndarray) -> None:
        data.ctrl[self._hand_act] = self._ctrl_center + action[:20] * self._ctrl_half
        pos = data.qpos[self._slide_qpos]
        target = np.clip(pos + action[20:23] * self.pos_scale, FOREARM_LOW, FOREARM_HIGH)
        data.ctrl[self._forearm_act] = (target - pos) / self._dt

    # -- state -------------------------------------------------------------------------------
    def forearm_pos(self, data: mujoco.MjData) -> np.ndarray:
        """World position of the forearm origin (the three slide coordinates).

        Example:
            >>> import gymnasium as gym
            >>> import tbc.envs
            >>> u = gym.make("tbc/HandPush-v0").unwrapped
            >>> u.robot.forearm_pos(u.data).round(3).tolist()
            [0.88, 0.725, 0.611]
        """
        return data.qpos[self._slide_qpos].copy()

    def grip_pos(self, data: mujoco.MjData) -> np.ndarray:
        return data.site_xpos[self._grasp_site]

    def palm_pos(self, data: mujoco.MjData) -> np.ndarray:
        """World position of the palm centre (site ``robot0:palm_center``).

        Example:
            >>> import gymnasium as gym
            >>> import tbc.envs
            >>> u = gym.make("tbc/HandPush-v0").unwrapped
            >>> bool(u.robot.palm_pos(u.data)[2] < u.robot.forearm_pos(u.data)[2])  # palm down
            True
        """
        return data.site_xpos[self._palm_site]

    def observe(self, model: mujoco.MjModel, data: mujoco.MjData, obj: ObjectState) -> np.ndarray:
        palm = data.site_xpos[self._palm_site]
        return np.concatenate(
            [
                data.qpos[self._slide_qpos],
                mat2euler(data.xmat[self._forearm].reshape(3, 3)),
                data.qvel[self._slide_qvel],
                palm,
                obj.pos - palm,
                data.qpos[self._hand_qpos],
                data.qvel[self._hand_qvel],
                obj.pos,
                obj.euler,
                obj.velp,
                obj.velr,
            ]
        )

    def robot_geom_mask(self, model: mujoco.MjModel) -> np.ndarray:
        return self.subtree_geom_mask(model, self._mount)

    def _servo_to(self, model: mujoco.MjModel, data: mujoco.MjData, goal: np.ndarray, steps: int, gain: float = 0.5) -> None:
        """Run ``steps`` env steps driving the forearm towards ``goal`` (hand controls unchanged)."""
        for _ in range(steps):
            delta = np.clip(gain * (goal - data.qpos[self._slide_qpos]), -self.pos_scale, self.pos_scale)
            data.ctrl[self._forearm_act] = delta / self._dt
            mujoco.mj_step(model, data, nstep=self.n_substeps)

    # -- grasped starts ----------------------------------------------------------------------
    def on_reset(self, model: mujoco.MjModel, data: mujoco.MjData, task: Any, rng: np.random.Generator) -> bool:
        """Reset hook: with probability ``grasped_start_fraction`` start a grasping task with the object held.

        Called after the task has placed the object. Draws from ``rng`` only when the fraction is > 0 and
        the task is a grasping task, so other episodes keep their random stream.

        Returns:
            Whether the episode starts grasped (also in :attr:`started_grasped`).

        Example:
            >>> import gymnasium as gym
            >>> import tbc.envs
            >>> env = gym.make("tbc/HandPickAndPlace-v0", robot_kwargs={"grasped_start_fraction": 1.0})
            >>> _ = env.reset(seed=0)  # reset calls on_reset
            >>> env.unwrapped.robot.started_grasped
            True
        """
        self.started_grasped = False
        if self.grasped_start_fraction > 0.0 and task.grasping and rng.uniform() < self.grasped_start_fraction:
            self.started_grasped = self.scripted_grasp(model, data, task)
        return self.started_grasped

    def scripted_grasp(self, model: mujoco.MjModel, data: mujoco.MjData, task: Any, lift: float = 0.08) -> bool:
        """Grasp the task object where it lies and lift it by ``lift`` m (about 25 simulated env steps).

        The forearm is put with the grasp site over the object and the palm 2 cm above it, the hand closes
        to :data:`GRASP_POSTURE` (:data:`SPHERE_GRASP_POSTURE` for a sphere) and the forearm rises. If the object does not come up with the hand
        (e.g. it lies where the hand cannot close on it) the state before the call is restored.

        Returns:
            Whether the object is held ``lift / 2`` or more above where it lay.

        Example:
            >>> import gymnasium as gym
            >>> import tbc.envs
            >>> u = gym.make("tbc/HandPickAndPlaceSphere-v0").unwrapped
            >>> _ = u.reset(seed=0)
            >>> z0 = u.task.object_state(u.data).pos[2]
            >>> u.robot.scripted_grasp(u.model, u.data, u.task), bool(u.task.object_state(u.data).pos[2] - z0 > 0.05)
            (True, True)
        """
        kind = mujoco.mjtState.mjSTATE_INTEGRATION
        saved = np.empty(mujoco.mj_stateSize(model, kind))
        mujoco.mj_getState(model, data, saved, kind)
        start = task.object_state(data).pos
        offset = GRASP_OFFSET + _GRASP_SHIFT[task.obj.shape]
        grasp = self._grasp_ctrl[task.obj.shape]
        target = np.clip(start - offset, FOREARM_LOW, FOREARM_HIGH)
        data.qpos[self._slide_qpos] = target
        data.qvel[self._slide_qvel] = 0.0
        data.qpos[self._hand_qpos] = 0.0
        data.qvel[self._hand_qvel] = 0.0
        data.ctrl[self._hand_act] = self._open_ctrl
        data.ctrl[self._forearm_act] = 0.0
        mujoco.mj_forward(model, data)
        plan = ((self._open_ctrl, target, 2), (grasp, target, 12), (grasp, target + [0, 0, lift], 12))
        for ctrl, goal, steps in plan:
            data.ctrl[self._hand_act] = ctrl
            self._servo_to(model, data, np.clip(goal, FOREARM_LOW, FOREARM_HIGH), steps)
        held = task.object_state(data).pos[2] - start[2] >= lift / 2
        if not held:
            mujoco.mj_setState(model, data, saved, kind)
        data.time = saved[0]
        mujoco.mj_forward(model, data)
        return bool(held)


class HandTipsRobot(HandRobot):
    """The Shadow Hand observed from its fingertips: :class:`HandRobot` with another reference point.

    Everything but two observation features is :class:`HandRobot`'s (scene, actions, teachers, grasped
    starts). Features ``9:12`` are the centroid of the five fingertip sites (:data:`FINGERTIP_SITES`)
    instead of the palm centre, and ``12:15`` are ``object position - centroid``. The fingertips are what
    touches the object when the hand pushes: while the scripted teacher pushes a box, the centroid stays
    about 1.8 cm behind and 2.4 cm above the leading fingertip, the grasp site 3.7 / 4.1 cm. A shared
    space trained on Hand twins seen this way transfers Push to YuMi better than one trained on the palm
    features (see docs/lab.md, *Hand -> YuMi from the fingertips*).

    The robot has its own name (``"HandTips"``) and env ids (``tbc/HandTips<Task>-v0``), so twin data and
    models record which layout they were made with, and a model trained on one refuses the other.

    Example:
        >>> import gymnasium as gym
        >>> import numpy as np
        >>> import tbc.envs  # registers the ids
        >>> env = gym.make("tbc/HandTipsPush-v0")
        >>> obs, _ = env.reset(seed=0)
        >>> u = env.unwrapped
        >>> bool(np.allclose(obs["observation"][9:12], u.robot.tips_centroid(u.data), atol=1e-6))
        True
    """

    name = "HandTips"

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self._tip_sites = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, n) for n in FINGERTIP_SITES])
        if self._tip_sites.min() < 0:
            raise RuntimeError(f"the compiled model lacks the fingertip sites {FINGERTIP_SITES}")
        super().bind(model, data)

    def tips_centroid(self, data: mujoco.MjData) -> np.ndarray:
        """World position of the centroid of the five fingertip sites.

        Example:
            >>> import gymnasium as gym
            >>> import tbc.envs
            >>> u = gym.make("tbc/HandTipsPush-v0").unwrapped
            >>> bool(u.robot.tips_centroid(u.data)[0] > u.robot.palm_pos(u.data)[0] + 0.1)  # fingers along +x
            True
        """
        return data.site_xpos[self._tip_sites].mean(axis=0)

    def observe(self, model: mujoco.MjModel, data: mujoco.MjData, obj: ObjectState) -> np.ndarray:
        out = super().observe(model, data, obj)
        centroid = self.tips_centroid(data)
        out[9:12] = centroid
        out[12:15] = obj.pos - centroid
        return out
