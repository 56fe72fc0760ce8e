"""Scripted Shadow Hand teachers: Pick & Place and Push phase machines (box and sphere)."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from tbc.envs.hand_scene import GRASP_OFFSET
from tbc.teachers.base import ScriptedTeacher

__all__ = ["HandPickAndPlaceTeacher", "HandPushTeacher"]

#: Where the object centre should be relative to the forearm origin when the hand closes (the grasp
#: site's rest offset, plus the shape's small shift used by the robot's own scripted grasp).
_GRASP_FROM_FOREARM = {"box": GRASP_OFFSET.copy(), "sphere": GRASP_OFFSET + np.array([-0.002, 0.007, 0.002])}


class _HandTeacher(ScriptedTeacher):
    """Shared parts: the forearm is steered by its own (exact) position, the hand by named postures.

    The *rake* posture (the four fingers bent 90 degrees at the knuckles, tips pointing at the table) is the
    pusher of :class:`HandPushTeacher` and the body that visits via points in :class:`HandPickAndPlaceTeacher`.
    """

    #: Fingertip discs in the rake posture, (x, y) from the forearm origin (FF, MF, RF, LF), their radius,
    #: and the fingertips' depth below the forearm origin (measured in the rake posture).
    fingers = np.array([[0.3795, 0.033], [0.3835, 0.011], [0.3795, -0.011], [0.371, -0.0315]])
    finger_radius = 0.008
    tip_depth = 0.109
    tip_clearance = 0.015  # fingertips above the table while pushing

    def __init__(self, env: Any, **kwargs: Any) -> None:
        super().__init__(env, **kwargs)
        self.rake_hand = self._posture(env, {f"{f}J2": 1.571 for f in ("FF", "MF", "RF", "LF")})
        self.shape = self.task.obj.shape
        self.half = float(self.task.obj.half_size)
        self.table_z = float(self.top[2])
        self.pos_scale = float(self.robot.pos_scale)
        self.dt = float(getattr(env, "unwrapped", env).dt)
        self.open_hand = self.robot.posture_action("open")
        self.grasp_hand = self.robot.posture_action("grasp", self.shape)
        self.hold_hand = self.grasp_hand
        self.offset = _GRASP_FROM_FOREARM[self.shape]

    def _posture(self, env: Any, targets: dict[str, float]) -> np.ndarray:
        """The 20 hand dims of an action holding actuator targets (e.g. ``{"FFJ2": 1.5}`` rad), others 0."""
        m = getattr(env, "unwrapped", env).model
        hand = self._hand_actuators(env)
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a).split(":A_")[-1] for a in hand]
        lo, hi = m.actuator_ctrlrange[hand].T
        ctrl = np.clip([targets.get(n, 0.0) for n in names], lo, hi)
        return (ctrl - (lo + hi) / 2) / ((hi - lo) / 2)

    @staticmethod
    def _hand_actuators(env: Any) -> list[int]:
        """Ids of the hand's 20 actuators in model order (the action order): all but the forearm servos."""
        m = getattr(env, "unwrapped", env).model
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in range(m.nu)]
        return [a for a, n in enumerate(names) if "forearm" not in n]

    def _knuckles(self, env: Any) -> np.ndarray:
        """Action indices of the four fingers' knuckle (MCP flexion, ``J2``) actuators."""
        m = getattr(env, "unwrapped", env).model
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in self._hand_actuators(env)]
        return np.array(
            [k for k, n in enumerate(names) if n[-4:-2] in ("FF", "MF", "RF", "LF") and n.endswith("J2")]
        )

    def _pusher(self, d: np.ndarray) -> tuple[np.ndarray, float]:
        """Centre (from the forearm, xy) of the finger(s) leading along ``d`` and their half span across it."""
        score = self.fingers @ d
        lead = self.fingers[score > score.max() - 0.004]
        across = np.array([-d[1], d[0]])
        span = float(np.ptp(lead @ across)) / 2 if len(lead) > 1 else 0.0
        return lead.mean(axis=0), span

    def _move(self, target: np.ndarray, forearm: np.ndarray, gain: float, max_step: float) -> np.ndarray:
        """Forearm action covering ``gain`` of the way to ``target``, at most ``max_step`` m per axis."""
        delta = np.clip(gain * (target - forearm), -max_step, max_step)
        return np.clip(delta / self.pos_scale, -1.0, 1.0)

    def _count(self, i: int, reset: bool = False) -> int:
        if reset:
            self._memory["count"][i] = 0
        else:
            self._memory["count"][i] += 1
        return int(self._memory["count"][i])

    def _reset_memory(self, mask: np.ndarray, obs: np.ndarray, goal: np.ndarray) -> None:
        n = mask.shape[0]
        if "count" not in self._memory:
            self._memory["count"] = np.zeros(n, dtype=np.int64)
            self._memory["anchor"] = np.zeros((n, 3))  # a forearm position to hold
        self._memory["count"][mask] = 0


class HandPickAndPlaceTeacher(_HandTeacher):
    """Shadow Hand Pick & Place (box or sphere) as a phase machine.

    Phases: ``start`` (straight to ``carry`` when the episode starts with the object in the hand),
    ``rise`` (open, up to a safe height), ``above`` (grasp point 8 cm over the object until aligned),
    ``descend`` (grasp point onto the object centre; back to ``above`` if it moved), ``close`` (forearm
    held still, hand to the grasp posture for 12 steps), ``lift``, ``carry`` (the object, not the hand,
    steered to the goal, travelling 6 cm above the table; table goals are held 2 cm up) and ``hold``; from
    ``lift`` on, losing the object sends it back to ``rise``. With ``via_prob``:
    ``via_above`` / ``via_lower`` first (the rake's leading fingertip visits the episode's via point beside
    the object), then ``rise``. No touches (``touch_prob``).

    The grasp point is found from the forearm position (exact: the slide coordinates) plus the grasp
    site's rest offset, as in :meth:`tbc.envs.hand.HandRobot.scripted_grasp`.

    Example:
        >>> import gymnasium as gym
        >>> import tbc.envs
        >>> from tbc.teachers import HandPickAndPlaceTeacher
        >>> env = gym.make("tbc/HandPickAndPlace-v0")
        >>> teacher = HandPickAndPlaceTeacher(env)
        >>> obs, _ = env.reset(seed=0)
        >>> for t in range(100):
        ...     obs, r, term, trunc, info = env.step(teacher.act(obs, first=t == 0))
        >>> float(info["is_success"])
        1.0
    """

    phases = ("start", "rise", "above", "descend", "close", "lift", "carry", "hold", "via_above", "via_lower")
    supports_via = True
    supports_touch = False  # the fingertips' height is known only kinematically: a touch could not tell contact
    hover = 0.08
    close_steps = 12
    lift_height = 0.06
    table_clearance = 0.02
    align_tol = 0.005  # m, grasp point to object centre (per xy and z) before closing
    #: Extra knuckle flexion (action units, +0.15 = +0.12 rad) over the robot's box grasp posture: a
    #: firmer hold that lets the box slip out less when the forearm shakes (action noise).
    box_knuckle_extra = 0.15

    def __init__(self, env: Any, **kwargs: Any) -> None:
        super().__init__(env, **kwargs)
        if self.shape == "box":
            self.grasp_hand = self.grasp_hand.copy()
            self.grasp_hand[self._knuckles(env)] += self.box_knuckle_extra
            self.hold_hand = self.grasp_hand

    def _act(self, i: int, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        forearm, obj = obs[0:3], obs[63:66]
        phase = self._in_phase(i)
        grasp_at = obj - self.offset  # forearm position that puts the grasp point on the object
        rest_z = self.table_z + self.half
        if phase == "start":  # an episode may start with the object already in the hand (grasped starts)
            in_hand = np.linalg.norm(obj - (forearm + self.offset)) < 0.08 and obj[2] > rest_z + 0.02
            if in_hand:  # no via point: it would drop the object
                self._memory["via_on"][i] = False
            phase = "carry" if in_hand else "via_above" if self.via_target(i, obj) is not None else "rise"
            self._set_phase(i, phase)
        if phase in ("via_above", "via_lower"):
            return self._via(i, forearm, obj, obs, goal)
        if phase == "rise":
            target = forearm.copy()
            target[2] = grasp_at[2] + self.hover
            if forearm[2] > grasp_at[2] + self.hover - 0.02:
                self._set_phase(i, "above")
            return np.r_[self.open_hand, self._move(target, forearm, 0.8, 0.05)]
        if phase == "above":
            target = grasp_at + [0, 0, self.hover]
            err = target - forearm
            if np.linalg.norm(err[:2]) < self.align_tol and abs(err[2]) < 0.02:
                self._set_phase(i, "descend")
            return np.r_[self.open_hand, self._move(target, forearm, 0.7, 0.05)]
        if phase == "descend":
            err = grasp_at - forearm
            if np.linalg.norm(err[:2]) > 0.01:
                self._set_phase(i, "above")
            elif np.linalg.norm(err[:2]) < self.align_tol and abs(err[2]) < self.align_tol:
                self._set_phase(i, "close")
                self._count(i, reset=True)
                self._memory["anchor"][i] = grasp_at
            return np.r_[self.open_hand, self._move(grasp_at, forearm, 0.6, 0.02)]
        if phase == "close":  # forearm held where the closing started (action noise would random-walk it)
            if self._count(i) >= self.close_steps:
                self._set_phase(i, "lift")
            return np.r_[self.grasp_hand, self._move(self._memory["anchor"][i], forearm, 0.6, 0.01)]
        # lift / carry / hold: the object is (supposedly) in the hand
        held = obj - (forearm + self.offset)
        on_table = obj[2] < rest_z + 0.005 and forearm[2] > grasp_at[2] + 0.03
        if np.linalg.norm(held) > 0.12 or on_table:  # lost it: open, go up and start over
            self._set_phase(i, "rise")
            return np.r_[self.open_hand, 0.0, 0.0, 0.5]
        if phase == "lift":
            target = forearm.copy()
            target[2] += 0.03
            if obj[2] > rest_z + self.lift_height - 0.01 or obj[2] > goal[2]:
                self._set_phase(i, "carry")
            return np.r_[self.hold_hand, self._move(target, forearm, 1.0, 0.015)]
        to_goal = goal - obj
        aim = goal.copy()
        # hold table goals a little up (pressing the fingers on the table squeezes the object out)
        aim[2] = max(goal[2], rest_z + self.table_clearance)
        if np.linalg.norm(to_goal[:2]) > 0.03:  # travel above the table
            aim[2] = max(aim[2], rest_z + self.lift_height)
        if phase == "carry" and np.linalg.norm(aim - obj) < 0.01:
            self._set_phase(i, "hold")
            self._memory["anchor"][i] = forearm
        if phase == "hold" and np.linalg.norm(aim - obj) < 0.015:  # dead band: stay, don't creep after a slip
            return np.r_[self.hold_hand, self._move(self._memory["anchor"][i], forearm, 0.6, 0.01)]
        if phase == "hold":
            self._memory["anchor"][i] = forearm
        return np.r_[self.hold_hand, self._move(forearm + (aim - obj), forearm, 0.5, 0.02)]

    def _via(self, i: int, forearm: np.ndarray, obj: np.ndarray, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Visit the via point with the rake's fingertips (the Push teacher's pusher), then start the task.

        The leading finger for a push from the via point towards the object goes to the point, its tip
        lowered by ``half - tip_clearance`` (a via point at the object centre's height puts the tip where
        :class:`HandPushTeacher` pushes, 1.5 cm above the table).
        """
        d = (obj - self.via_target(i, obj))[:2]
        finger, _ = self._pusher(d / max(float(np.linalg.norm(d)), 1e-6))
        drop = self.half - self.tip_clearance
        tips = forearm + np.r_[finger, -self.tip_depth]
        step = self._via_progress(i, tips + [0.0, 0.0, drop], obj)
        if step is None:
            self._set_phase(i, "rise")
            return self._act(i, obs, goal)
        via, lowering = step
        at = via - np.r_[finger, -self.tip_depth + drop]  # forearm position that puts the tip on the point
        if lowering:
            return np.r_[self.rake_hand, self._move(at, forearm, 0.7, 0.03)]
        clear = obj[2] + self.half + 0.02 + self.tip_depth  # forearm height with the tips over the object
        above = np.r_[at[:2], max(at[2] + 0.06, clear)]
        if np.linalg.norm((above - forearm)[:2]) < 0.01:
            self._set_phase(i, "via_lower")
        if forearm[2] < clear - 0.01 and np.linalg.norm((above - forearm)[:2]) > 0.02:
            return np.r_[self.rake_hand, self._move(np.r_[forearm[:2], above[2]], forearm, 1.0, 0.05)]  # clear it
        return np.r_[self.rake_hand, self._move(above, forearm, 0.7, 0.05)]


class HandPushTeacher(_HandTeacher):
    """Shadow Hand Push (box or sphere): a rake of four fingertips pushes the object along the goal line.

    The four fingers bend 90 degrees at the knuckles, so their tips point at the table: seen from above,
    four discs (the vertical finger capsules) in a row across y, about 0.38 m ahead of the forearm, the only
    part of the hand that reaches below the object's top. For a push direction ``d`` (object to goal) the
    finger furthest along ``d`` pushes (the two middle fingers together for pushes along x), placed right
    behind the object on the goal line, so a sphere rolls where the disc-to-centre line points.

    Phases: ``rise`` (fingertips above the object before any sideways move), ``above`` (over the pre-push
    point), ``lower`` (fingertips 1.5 cm above the table), ``push`` (advance along ``d``; back to ``rise``
    when the object leaves the line) and ``hold``.

    Example:
        >>> import gymnasium as gym
        >>> import tbc.envs
        >>> from tbc.teachers import HandPushTeacher
        >>> env = gym.make("tbc/HandPush-v0")
        >>> teacher = HandPushTeacher(env)
        >>> obs, _ = env.reset(seed=0)
        >>> for t in range(100):
        ...     obs, r, term, trunc, info = env.step(teacher.act(obs, first=t == 0))
        >>> float(info["is_success"])
        1.0
    """

    phases = ("rise", "above", "lower", "push", "hold")
    margin = 0.02  # gap between finger and object at the pre-push point
    push_gain = 0.5
    push_speed = 0.02  # m per step
    freeze_dist = 0.04  # the push direction is frozen when the object is this close to the goal
    roll_decel = 0.6  # m/s^2, a conservative deceleration of the rolling ball (rolling friction 0.003)

    def __init__(self, env: Any, **kwargs: Any) -> None:
        super().__init__(env, **kwargs)
        self.push_z = self.table_z + self.tip_clearance + self.tip_depth
        self.travel_z = self.table_z + 2 * self.half + 0.025 + self.tip_depth
        # a box can present its corner: keep the pre-push point clear of its half diagonal
        self.reach = self.half * (np.sqrt(2.0) if self.shape == "box" else 1.0)

    def _reset_memory(self, mask: np.ndarray, obs: np.ndarray, goal: np.ndarray) -> None:
        super()._reset_memory(mask, obs, goal)
        n = mask.shape[0]
        if "dir" not in self._memory:
            self._memory.update(dir=np.zeros((n, 2)), dir_set=np.zeros(n, dtype=bool))
        self._memory["dir_set"][mask] = False

    def _act(self, i: int, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        forearm, obj = obs[0:3], obs[63:66]
        to_goal = (goal - obj)[:2]
        dist = float(np.linalg.norm(to_goal))
        d = to_goal / max(dist, 1e-6)
        finger, span = self._pusher(d)
        touch = self.half + self.finger_radius  # finger centre to object centre at contact
        pre = obj[:2] - (self.reach + self.finger_radius + self.margin) * d - finger  # forearm xy
        phase = self._in_phase(i)
        mem = self._memory
        if phase == "hold" and dist > 0.03:
            self._set_phase(i, "rise")
            phase = "rise"
        if phase in ("rise", "above", "lower"):
            mem["dir_set"][i] = False  # a new push plans its direction afresh
        if phase == "rise":
            if forearm[2] > self.travel_z - 0.01:
                self._set_phase(i, "above")
                phase = "above"
            else:
                return np.r_[
                    self.rake_hand, self._move(np.r_[forearm[:2], self.travel_z], forearm, 1.0, 0.05)
                ]
        if phase == "above":
            target = np.r_[pre, self.travel_z]
            if np.linalg.norm(target[:2] - forearm[:2]) < 0.006:
                self._set_phase(i, "lower")
            return np.r_[self.rake_hand, self._move(target, forearm, 0.7, 0.05)]
        if phase == "lower":
            target = np.r_[pre, self.push_z]
            if np.linalg.norm(target[:2] - forearm[:2]) > 0.02:
                self._set_phase(i, "rise")
            elif abs(self.push_z - forearm[2]) < 0.006:
                self._set_phase(i, "push")
            return np.r_[self.rake_hand, self._move(target, forearm, 0.7, 0.03)]
        # push / hold: keep the object ahead of the pushing finger, on the line to the goal
        if phase == "push" and (dist > self.freeze_dist or not mem["dir_set"][i]):
            mem["dir"][i], mem["dir_set"][i] = d, True
        d = mem["dir"][i]  # frozen for the last few cm (it would swing round as the object passes the goal)
        finger, span = self._pusher(d)
        touch = self.half + self.finger_radius  # finger centre to object centre at contact
        rel = obj[:2] - (forearm[:2] + finger)
        along = float(rel @ d)
        lateral = abs(rel[0] * d[1] - rel[1] * d[0])
        if phase == "push" and (dist < 0.015 or to_goal @ d < 0.005):  # there, or passing it
            self._set_phase(i, "hold")
            mem["anchor"][i] = np.r_[forearm[:2] - 0.015 * d, self.push_z]  # back off a little, then stay
            phase = "hold"
        if phase == "hold":
            return np.r_[self.rake_hand, self._move(mem["anchor"][i], forearm, 0.5, 0.01)]
        if along < self.finger_radius or lateral > 0.01 + span:
            self._set_phase(i, "rise")
            return np.r_[self.rake_hand, 0.0, 0.0, 1.0]
        step = min(dist, 0.04)
        target = obj[:2] - touch * d + step * d - finger
        gain = self.push_gain if dist > 0.06 else 0.6 * self.push_gain
        speed = self.push_speed
        if self.shape == "sphere":  # a released ball rolls on: no faster than it can coast to a stop
            speed = min(speed, self.dt * np.sqrt(2.0 * self.roll_decel * dist))
        return np.r_[self.rake_hand, self._move(np.r_[target, self.push_z], forearm, gain, speed)]

    def pusher_point(self, obs: np.ndarray, goal: np.ndarray, i: int = 0) -> np.ndarray:
        """World position of the fingertip(s) that push the object in episode ``i`` (what meets the object).

        The rake's leading finger(s) for the episode's push direction (the frozen one once the push has set
        it, else object to goal), at their tip depth below the forearm origin. The grasp site (the robot's
        grip point, under the palm) lies about 4 cm behind and 4 cm above it while the hand pushes (medians
        over the push steps of 20 episodes), so a student that follows the grip point does not follow what
        pushes.

        Args:
            obs: the env's ``observation`` vector (forearm position first, the object at ``63:66``).
            goal: the desired goal (world frame).
            i: the episode index in a batched teacher.

        Raises:
            ValueError: If ``obs`` is not a Hand observation (75 values) or ``goal`` not a 3-vector.

        Example:
            >>> import gymnasium as gym
            >>> import tbc.envs
            >>> from tbc.teachers import make_teacher
            >>> env = gym.make("tbc/HandPush-v0")
            >>> teacher = make_teacher(env)
            >>> obs, _ = env.reset(seed=0)
            >>> teacher.pusher_point(obs["observation"], obs["desired_goal"]).shape
            (3,)
        """
        obs, goal = np.asarray(obs, dtype=np.float64), np.asarray(goal, dtype=np.float64)
        if obs.shape != (75,) or goal.shape != (3,):
            raise ValueError(f"pusher_point needs a Hand observation of shape (75,) and a goal of shape (3,); "
                             f"got {obs.shape} and {goal.shape}")
        forearm, obj = obs[0:3], obs[63:66]
        to_goal = (goal - obj)[:2]
        d = to_goal / max(float(np.linalg.norm(to_goal)), 1e-6)
        mem = self._memory
        if "dir_set" in mem and i < len(mem["dir_set"]) and mem["dir_set"][i]:
            d = mem["dir"][i]
        finger, _ = self._pusher(d)
        return np.r_[forearm[:2] + finger, forearm[2] - self.tip_depth]
