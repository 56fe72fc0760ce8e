"""Scripted YuMi teachers: the constrained YuMi (4-D) and full joint control (16-D, through differential IK).

Both grasp the way the constrained YuMi is built to: the two grippers straddle the object (gap
:attr:`YumiConstrainedTeacher.open_gap`), squeeze it between them and carry it. The same phase machine
plans a grasp-centre motion and a gap for both robots; the full-control teacher turns that plan into
joint-target deltas with :class:`~tbc.controllers.diff_ik.DifferentialIK` on the observed joint angles.

Phases: ``start``; ``press`` (button variant: touch the button with both grippers until the object
appears); ``to_plate`` / ``rotate`` (platform variant: push the plate to turn the pocket within reach);
``approach`` (open, above and then around the object); ``squeeze`` (close the gap until both grippers
hold the object); ``carry`` (move the object to the goal at a limited speed; back to ``approach`` if it
slips out); ``hold``.

Push uses the same machine with the goal on the table: the object is clamped between the grippers and
slid along the table (a two-sided push), which is how a robot that grasps by squeezing pushes reliably.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from tbc.controllers.diff_ik import GAP_RANGE, constrained_gripper_targets, make_yumi_ik
from tbc.envs.yumi import FINGER_HOLD, YUMI_REST_QPOS
from tbc.teachers.base import ScriptedTeacher

__all__ = ["YumiConstrainedTeacher", "YumiFullTeacher"]

_MAX_GAP_STEP = 0.05  # the constrained robot's gap rate limit [m/step]


def _gap_action(gap: float) -> float:
    lo, hi = GAP_RANGE
    return float(np.clip(2.0 * (gap - lo) / (hi - lo) - 1.0, -1.0, 1.0))


def _limit(v: np.ndarray, vmax: float) -> np.ndarray:
    n = float(np.max(np.abs(v)))
    return v if n <= vmax else v * (vmax / n)


class YumiConstrainedTeacher(ScriptedTeacher):
    """Phase machine for the constrained YuMi on every task (Push, Pick & Place, button, platform).

    Gains are in action units per metre of error (an action of 1 moves the commanded grasp centre 5 cm).

    Example:
        >>> import gymnasium as gym
        >>> import tbc.envs
        >>> from tbc.teachers import make_teacher
        >>> env = gym.make("tbc/YumiConstrainedPickAndPlace-v0")
        >>> teacher = make_teacher(env)
        >>> obs, _ = env.reset(seed=0)
        >>> for t in range(50):
        ...     obs, r, *_ = env.step(teacher.act(obs, first=t == 0))
        >>> bool(r == 0.0)
        True
    """

    phases = ("start", "press", "to_plate", "rotate", "approach", "squeeze", "carry", "hold", "via_above", "via_lower")
    supports_via = True
    gain = 10.0
    lead = 0.5  # fraction of the last step's motion by which the command leads the measured position
    max_speed = 0.8  # |action| while travelling (1 m/s)
    carry_speed = 0.4  # |action| while carrying (0.5 m/s)
    open_gap = 0.13
    squeeze_gap = 0.05
    hover = 0.06
    lost_distance = 0.035
    carry_height = 0.02  # lift above the table before moving sideways (no drag on the table)
    reach_radius = 0.12  # platform: the pocket is within reach this close to the workspace centre
    push_points = (-0.1, -0.15, -0.2, 0.1, 0.06, 0.15)  # platform: where to push (from the hinge) [m]
    push_low = np.array([-0.14, -0.27])  # platform: box the right gripper pushes in (xy) [m]
    push_high = np.array([0.19, 0.08])
    push_behind = 0.1  # platform: start a push this far from the plate's axis (its half-width is 0.05)
    push_rate = 2.5  # platform: plate turn rate while pushing [rad/s] (faster throws the object out)
    push_gap = 0.2  # platform: gap while pushing with the right gripper (the left one stays clear)
    push_z = 0.015  # platform: right-gripper height while pushing the plate's edge

    def __init__(self, env: Any, **kwargs: Any) -> None:
        super().__init__(env, **kwargs)
        name = self.task.name
        self.has_button = name == "PickAndPlaceButton"
        self.has_platform = name == "PickAndPlacePlatform"
        self.half = float(self.task.obj.half_size)
        self._lead = np.zeros(3)
        self._right = np.zeros(3)
        ws = self.robot.workspace
        self.center = np.array([*ws.center, 0.0]) + self.top
        if self.has_button:
            self.button = self.top + np.array([*self.task.button_pos, 0.0])
        self.grasp_dz = 0.0
        if self.has_platform:
            self.hinge = self.top + np.array([*self.task.hinge_pos, 0.0])
            self.plate_z = self.top[2] + self.task.plate_top()
            self.grasp_dz = 0.008  # grasp a little high: the pads stay above the pocket's rims
            self.carry_height = 0.05  # lift the object clear of the rims

    # -- observation layout ------------------------------------------------------------------
    def _state(self, obs: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """Grasp centre, gap between the gripper centres, object position."""
        self._right = obs[9:12]
        return obs[0:3], float(np.linalg.norm(obs[6:9] - obs[9:12])), obs[18:21]

    def _object_position(self, obs: np.ndarray) -> np.ndarray:
        return obs[18:21]

    def _reset_memory(self, mask: np.ndarray, obs: np.ndarray, goal: np.ndarray) -> None:
        b = mask.shape[0]
        for key, shape in (("count", ()), ("last_gap", ()), ("last_obj", (3,))):
            if key not in self._memory:
                self._memory[key] = np.zeros((b, *shape))
        self._memory["count"][mask] = 0
        self._memory["last_gap"][mask] = 1.0
        self._memory["last_obj"][mask] = obs[mask][:, 18:21]
        if "push_s" not in self._memory:
            self._memory["push_s"] = np.zeros(b)
        self._memory["push_s"][mask] = 0.0

    def _act(self, i: int, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        grasp, gap, obj = self._state(obs)
        self._lead = self.lead * obs[3:6]  # the commanded grasp centre runs ahead of the measured one
        move, gap_cmd = self.plan(i, grasp, gap, obj, goal)
        return np.r_[_gap_action(gap_cmd), move]

    # -- the phase machine -------------------------------------------------------------------
    def _toward(self, target: np.ndarray, grasp: np.ndarray, vmax: float, gain: float | None = None) -> np.ndarray:
        err = target - grasp - self._lead
        return _limit((self.gain if gain is None else gain) * err, vmax)

    def plan(self, i: int, grasp: np.ndarray, gap: float, obj: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, float]:
        """One step of the phase machine: (grasp-centre motion in action units (3,), commanded gap [m])."""
        phase = self._in_phase(i)
        if phase == "start":
            if self.via_target(i, obj) is not None:
                phase = "via_above"
            elif self.has_button and obj[2] < self.top[2] - 0.1:
                phase = "press"
            elif self.has_platform and np.linalg.norm((obj - self.center)[:2]) > 0.12:
                phase = "to_plate"
            else:
                phase = "approach"
            self._set_phase(i, phase)
        if phase in ("via_above", "via_lower"):
            return self._via(i, grasp, gap, obj, goal)
        if phase == "press":
            appeared = obj[2] > self.top[2] - 0.1
            if appeared and not self._pressing_on(i):
                self._memory["count"][i] = 0
                self._set_phase(i, "approach")
                return self.plan(i, grasp, gap, obj, goal)
            above = not appeared and np.linalg.norm((grasp - self.button)[:2]) > 0.01
            target = self.button + ([0, 0, 0.05] if above else [0, 0, -0.02])
            return self._toward(target, grasp, self.max_speed), self.squeeze_gap
        if phase in ("to_plate", "rotate"):
            return self._rotate(i, grasp, obj)
        if phase == "approach":
            return self._approach(i, grasp, gap, obj)
        if phase == "squeeze":
            return self._squeeze(i, grasp, gap, obj)
        if phase in ("carry", "hold"):
            rel = obj - grasp
            if np.linalg.norm(rel) > self.lost_distance or gap > self.open_gap - 0.02:
                self._set_phase(i, "approach")
                return np.zeros(3), self.open_gap
            if phase == "carry" and np.linalg.norm(goal - obj) < 0.01:
                self._set_phase(i, "hold")
            # lift first, travel at least carry_height above the table, come down over the goal
            dest = goal.copy()
            if np.linalg.norm((goal - obj)[:2]) > 0.02:
                dest[2] = max(goal[2], self.top[2] + self.half + self.carry_height)
                if obj[2] < dest[2] - 0.01:
                    dest[:2] = obj[:2]
            return self._toward(dest - rel, grasp, self.carry_speed), self.squeeze_gap
        raise RuntimeError(f"unknown phase {phase}")

    def _via(self, i: int, grasp: np.ndarray, gap: float, obj: np.ndarray,
             goal: np.ndarray) -> tuple[np.ndarray, float]:
        """Go above the via point, lower onto it (grippers at the squeeze gap), then start the task proper."""
        step = self._via_progress(i, grasp, obj)
        if step is None:
            self._set_phase(i, "press" if self.has_button and obj[2] < self.top[2] - 0.1 else "approach")
            return self.plan(i, grasp, gap, obj, goal)
        via, lowering = step
        if self.via_body == "pusher" and not self._memory["touch_on"][i]:
            via = via - self._leading_gripper(obj - via)
        if lowering:
            return self._toward(via, grasp, self.max_speed), self.squeeze_gap
        target = via + [0.0, 0.0, self.hover]
        if np.linalg.norm((target - grasp)[:2]) < 0.01:
            self._set_phase(i, "via_lower")
        if grasp[2] < obj[2] + 0.6 * self.hover and np.linalg.norm((target - grasp)[:2]) > 0.02:
            target = np.r_[grasp[:2], obj[2] + self.hover]  # clear the object before moving sideways
        return self._toward(target, grasp, self.max_speed), self.squeeze_gap

    def _leading_gripper(self, direction: np.ndarray) -> np.ndarray:
        """Offset from the grasp centre of the gripper that leads a push along ``direction`` (xy) at the
        squeeze gap: the grippers sit side by side along y, so it is ``(0, +-gap / 2, 0)``, or ``0`` (the
        pair pushes together) when neither leads by more than 4 mm."""
        d = direction[:2] / max(float(np.linalg.norm(direction[:2])), 1e-9)
        if self.squeeze_gap * abs(d[1]) <= 0.004:
            return np.zeros(3)
        return np.array([0.0, np.sign(d[1]) * self.squeeze_gap / 2, 0.0])

    def _approach(self, i: int, grasp: np.ndarray, gap: float, obj: np.ndarray) -> tuple[np.ndarray, float]:
        lateral = float(np.linalg.norm((obj - grasp)[:2]))
        target = obj + [0.0, 0.0, self.grasp_dz]
        # funnel: high while far, down around the object once above it
        target[2] += min(self.hover, max(0.0, 3.0 * (lateral - 0.01)))
        if gap < self.open_gap - 0.015:  # open before coming down
            target[2] = max(target[2], grasp[2])
        if lateral > 0.03 and grasp[2] < obj[2] + 0.6 * self.hover:  # low and not above it: rise first
            target = np.r_[grasp[:2], obj[2] + self.hover]
        if np.linalg.norm(target - grasp) < 0.01 and gap > self.open_gap - 0.015:
            self._set_phase(i, "squeeze")
            self._memory["count"][i] = 0
            self._memory["last_gap"][i] = gap
        return self._toward(target, grasp, self.max_speed), self.open_gap

    def _squeeze(self, i: int, grasp: np.ndarray, gap: float, obj: np.ndarray) -> tuple[np.ndarray, float]:
        mem = self._memory
        mem["count"][i] += 1
        closing = mem["last_gap"][i] - gap
        mem["last_gap"][i] = gap
        if gap < 2 * self.half + 0.005:  # closed on nothing: the object is not between the grippers
            self._set_phase(i, "approach")
        elif gap < 2 * self.half + 0.025 and abs(closing) < 0.001 and mem["count"][i] >= 3:
            self._set_phase(i, "carry")
        elif mem["count"][i] > 12:
            self._set_phase(i, "approach")
        return self._toward(obj + [0.0, 0.0, self.grasp_dz], grasp, self.max_speed), self.squeeze_gap

    def _rotate(self, i: int, grasp: np.ndarray, obj: np.ndarray) -> tuple[np.ndarray, float]:
        """Turn the plate counter-clockwise by pushing its edge with the right gripper (gap wide open)."""
        mem = self._memory
        moved = float(np.linalg.norm(obj - mem["last_obj"][i]))
        mem["last_obj"][i] = obj
        if np.linalg.norm((obj - self.center)[:2]) < self.reach_radius:  # within reach: rise, let it stop, pick
            if moved < 0.004 and grasp[2] > obj[2] + 0.04:
                self._set_phase(i, "approach")
            target = np.r_[grasp[:2], self.plate_z + 0.1]
            return self._toward(target, grasp, self.max_speed), self.open_gap
        # the plate angle follows from where the pocket (and so the object) is
        rel = (obj - self.hinge)[:2]
        a = float(np.arctan2(rel[1], rel[0]))
        u = np.array([np.cos(a), np.sin(a)])
        normal = np.array([-u[1], u[0]])

        def points(s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            motion = normal if s > 0 else -normal  # how the point s moves when the plate turns CCW
            point = self.hinge[:2] + s * u
            return point - self.push_behind * motion, point - 0.02 * motion, motion

        def feasible(s: float) -> bool:  # the start of the push and the point of contact are in reach
            behind, _, motion = points(s)
            both = np.stack([behind, behind + (self.push_behind - 0.07) * motion])
            return bool(np.all(both >= self.push_low) and np.all(both <= self.push_high))

        s = float(mem["push_s"][i])
        if s == 0.0 or not feasible(s):
            s = next((c for c in self.push_points if feasible(c)), self.push_points[-1])
            if s != mem["push_s"][i]:
                mem["push_s"][i] = s
                self._set_phase(i, "to_plate")
        behind, push, motion = points(s)
        offset = np.array([0.0, 0.5 * self.push_gap, 0.0])  # right gripper -> grasp centre
        right = self._right
        if self._in_phase(i) == "to_plate":
            dist = float(np.linalg.norm(right[:2] - behind))
            travel = dist > 0.08  # a long way (maybe over the plate and the object): travel high
            target = np.r_[behind, self.push_z + (0.09 if travel else 0.0)]
            if travel and right[2] < self.push_z + 0.07:  # rise first
                target[:2] = right[:2]
            if dist < 0.015 and abs(right[2] - self.push_z) < 0.008:
                self._set_phase(i, "rotate")
            return self._toward(target + offset, grasp, self.max_speed), self.push_gap
        if np.linalg.norm(right[:2] - push) > 0.1:
            self._set_phase(i, "to_plate")
        target = np.r_[push, self.push_z]
        # turn at push_rate (action 1 = 1.25 m/s), slower as the pocket nears the reach circle (no coasting past it)
        remaining = float(np.linalg.norm((obj - self.center)[:2])) - self.reach_radius
        speed = self.push_rate * abs(s) * 0.8 * float(np.clip(remaining / 0.15, 0.4, 1.0))
        return self._toward(target + offset, grasp, speed), self.push_gap


class YumiFullTeacher(YumiConstrainedTeacher):
    """The constrained phase machine on YuMi under full joint control, through differential IK.

    The teacher tracks the robot's joint targets the way the robot updates them (previous target plus the
    action's delta, kept within ``max_lead`` of the observed joints; noise added by ``noise`` is not
    tracked, the ``max_lead`` clip re-synchronises). Each step the planned grasp-centre motion and gap
    become gripper-centre targets from the targets' forward kinematics (side by side along world y,
    orientations :data:`~tbc.controllers.diff_ik.CONSTRAINED_QUAT`), two damped-least-squares iterations
    from the tracked targets turn them into new joint targets, and the action is their difference over the
    robot's ``joint_step``. Fingers: held at :data:`~tbc.envs.yumi.FINGER_HOLD` for the box, closed for the
    sphere (each gripper one flat paddle: a ball pressed into the slot between open pads pushes the
    fingers apart against their 20 N servos).

    Example:
        >>> import gymnasium as gym
        >>> import tbc.envs
        >>> from tbc.teachers import make_teacher
        >>> env = gym.make("tbc/YumiPush-v0")
        >>> teacher = make_teacher(env)
        >>> obs, _ = env.reset(seed=0)
        >>> teacher.act(obs, first=True).shape
        (16,)
    """

    def __init__(self, env: Any, **kwargs: Any) -> None:
        super().__init__(env, **kwargs)
        u = getattr(env, "unwrapped", env)
        self._model = u.model
        self._data = mujoco.MjData(u.model)
        self._ik = make_yumi_ik(u.model, rest_qpos=YUMI_REST_QPOS, max_pos_step=0.05)
        self._qadr = self.robot._arm_qpos
        self._sites = self.robot._sites
        self._lo, self._hi = self.robot._lo, self.robot._hi
        self._max_lead = float(self.robot.max_lead)
        self._step = float(self.robot.joint_step)
        self._pos_scale = 0.05
        self._finger = -1.0 if self.task.obj.shape == "sphere" else 1.0 - 2.0 * FINGER_HOLD / 0.02

    def _state(self, obs: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        left, right = obs[32:35], obs[35:38]
        self._right = right
        return 0.5 * (left + right), float(np.linalg.norm(left - right)), obs[38:41]

    def _object_position(self, obs: np.ndarray) -> np.ndarray:
        return obs[38:41]

    def _reset_memory(self, mask: np.ndarray, obs: np.ndarray, goal: np.ndarray) -> None:
        super()._reset_memory(mask, obs, goal)
        self._memory["last_obj"][mask] = obs[mask][:, 38:41]
        if "q_cmd" not in self._memory:
            self._memory["q_cmd"] = np.zeros((mask.shape[0], 14))
        self._memory["q_cmd"][mask] = obs[mask][:, 0:14]  # at a reset the targets are the joints

    def _act(self, i: int, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        grasp, gap, obj = self._state(obs)
        # the robot's joint targets run ahead of the measured joints: track them as the robot does
        # (previous target + delta, kept within max_lead of the measured joints), plan from there
        q = np.asarray(obs[0:14], dtype=np.float64)
        q_cmd = np.clip(self._memory["q_cmd"][i], q - self._max_lead, q + self._max_lead)
        data = self._data
        data.qpos[self._qadr] = q_cmd
        mujoco.mj_kinematics(self._model, data)
        sites = data.site_xpos[self._sites]
        grasp_cmd, gap_cmd_now = sites.mean(axis=0), float(np.linalg.norm(sites[0] - sites[1]))
        self._lead = grasp_cmd - grasp
        move, gap_cmd = self.plan(i, grasp, gap, obj, goal)
        gap_next = gap_cmd_now + float(np.clip(gap_cmd - gap_cmd_now, -_MAX_GAP_STEP, _MAX_GAP_STEP))
        left, right = constrained_gripper_targets(grasp_cmd + move * self._pos_scale, max(gap_next, 0.0))
        q_new = self._ik.solve(data, np.stack([left, right]), iterations=2).reshape(-1)
        dq = (q_new - q_cmd) / self._step
        for arm in (slice(0, 7), slice(7, 14)):  # at most one joint_step per joint, direction kept
            dq[arm] /= max(1.0, float(np.max(np.abs(dq[arm]))))
        self._memory["q_cmd"][i] = np.clip(q_cmd + dq * self._step, self._lo, self._hi)
        return np.r_[dq, self._finger, self._finger]
