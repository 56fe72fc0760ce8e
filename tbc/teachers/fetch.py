"""Scripted Fetch teachers: Push, Pick & Place, button and rotating-platform phase machines."""

from __future__ import annotations

import numpy as np

from tbc.teachers.base import ScriptedTeacher

__all__ = ["FetchPickAndPlaceTeacher", "FetchPushTeacher"]

OPEN, CLOSE = 1.0, -1.0


def _move(target: np.ndarray, grip: np.ndarray, gain: float) -> np.ndarray:
    return np.clip(gain * (target - grip), -1.0, 1.0)


class FetchPickAndPlaceTeacher(ScriptedTeacher):
    """Fetch Pick & Place (box, sphere, button, platform variants) as a phase machine.

    Phases: ``via_above`` / ``via_lower`` (with ``via_prob``: visit a via point low beside the object, fingers
    closed), ``press`` (button variant: touch the button until the object appears), ``rotate`` (platform
    variant: push the plate's near end until the pocket is within reach), ``rise``, ``hover`` (open, 3 cm
    above the object), ``descend``, ``grasp`` (close for a few steps), ``carry`` (to the goal; back to
    ``rise`` if the object slips out) and ``hold``.

    Example:
        >>> import gymnasium as gym
        >>> import tbc.envs
        >>> from tbc.teachers import FetchPickAndPlaceTeacher
        >>> env = gym.make("tbc/FetchPickAndPlace-v0")
        >>> teacher = FetchPickAndPlaceTeacher(env)
        >>> obs, _ = env.reset(seed=0)
        >>> for t in range(50):
        ...     obs, r, *_ = env.step(teacher.act(obs, first=t == 0))
        >>> teacher.phase_name(int(teacher._phase[0]))
        'hold'
    """

    phases = ("start", "press", "to_plate", "rotate", "rise", "hover", "descend", "grasp", "carry", "hold",
              "via_above", "via_lower")
    supports_via = True
    supports_press_lift = True
    gain = 15.0
    hover_height = 0.03
    grasp_steps = 3

    def __init__(self, env, **kwargs) -> None:
        super().__init__(env, **kwargs)
        name = self.task.name
        self.has_button = name == "PickAndPlaceButton"
        self.has_platform = name == "PickAndPlacePlatform"
        ws = self.robot.workspace
        self.center = np.array([*ws.center, 0.0]) + self.top
        if self.has_button:
            self.button = self.top + np.array([*self.task.button_pos, 0.0])
        if self.has_platform:
            self.hinge = self.top + np.array([*self.task.hinge_pos, 0.0])
            self.plate_z = self.top[2] + self.task.plate_top()

    def _reset_memory(self, mask, obs, goal) -> None:
        if "count" not in self._memory:
            self._memory["count"] = np.zeros(mask.shape[0], dtype=np.int64)
        self._memory["count"][mask] = 0
        if "last_obj" not in self._memory:
            self._memory["last_obj"] = np.zeros((mask.shape[0], 3))
        self._memory["last_obj"][mask] = obs[mask, 3:6]

    def _open(self, fingers: np.ndarray) -> float:
        """Open command; inside the platform's rimmed pocket the fingers open only to 3.5 cm each."""
        if not self.has_platform:
            return OPEN
        return float(np.clip(20.0 * (0.035 - fingers.mean()), -1.0, 1.0))

    def _act(self, i: int, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        grip, obj, fingers = obs[0:3], obs[3:6], obs[9:11]
        OPEN = self._open(fingers)  # noqa: N806
        phase = self._in_phase(i)
        if phase == "start":
            if self.via_target(i, obj) is not None:
                phase = "via_above"
            elif self.has_button and obj[2] < self.top[2] - 0.1:
                phase = "press"
            elif self.has_platform and np.linalg.norm((obj - self.center)[:2]) > 0.1:
                phase = "to_plate"
            else:
                phase = "rise"
            self._set_phase(i, phase)
        if phase in ("via_above", "via_lower"):
            return self._via(i, grip, obj, goal, obs)
        if phase == "press":
            appeared = obj[2] > self.top[2] - 0.1
            if appeared and not self._pressing_on(i):
                if grip[2] < self.top[2] + self.press_lift - 0.01:  # lift off the button, fingers closed
                    return np.r_[_move(np.r_[self.button[:2], self.top[2] + self.press_lift], grip, self.gain), CLOSE]
                self._memory["count"][i] = 0
                self._set_phase(i, "rise")
                return self._act(i, obs, goal)
            above = not appeared and np.linalg.norm((grip - self.button)[:2]) > 0.01
            target = self.button + ([0, 0, 0.05] if above else [0, 0, -0.01])
            return np.r_[_move(target, grip, self.gain), CLOSE]
        if phase in ("to_plate", "rotate"):
            return self._rotate(i, grip, obj)
        if phase == "rise":
            target = grip.copy()
            target[2] = max(grip[2], obj[2] + self.hover_height + 0.03)
            if grip[2] >= obj[2] + self.hover_height + 0.02:
                self._set_phase(i, "hover")
            return np.r_[_move(target, grip, self.gain), OPEN]
        if phase == "hover":
            target = obj + [0, 0, self.hover_height + (0.02 if self.has_platform else 0.0)]
            if np.linalg.norm((target - grip)[:2]) > 0.03:  # stay clear of the object while travelling
                target[2] += 0.03
            if np.linalg.norm((target - grip)[:2]) < 0.005 and abs(target[2] - grip[2]) < 0.01:
                self._set_phase(i, "descend")
            return np.r_[_move(target, grip, self.gain), OPEN]
        if phase == "descend":
            target = obj.copy()
            if self.has_platform:
                target[2] += 0.005
            if np.linalg.norm((obj - grip)[:2]) > 0.02:
                self._set_phase(i, "hover")
            elif abs(target[2] - grip[2]) < 0.005:
                self._set_phase(i, "grasp")
                self._memory["count"][i] = 0
            return np.r_[_move(target, grip, self.gain), OPEN]
        if phase == "grasp":
            self._memory["count"][i] += 1
            if self._memory["count"][i] >= self.grasp_steps:
                self._set_phase(i, "carry")
            return np.r_[np.zeros(3), CLOSE]
        if phase in ("carry", "hold"):
            if np.linalg.norm(obj - grip) > 0.03 or fingers.sum() < 0.004:  # lost the object
                self._set_phase(i, "rise")
                return np.r_[np.zeros(3), OPEN]
            if phase == "carry" and np.linalg.norm(goal - obj) < 0.01:
                self._set_phase(i, "hold")
            return np.r_[_move(grip + (goal - obj), grip, self.gain), CLOSE]
        raise RuntimeError(f"unknown phase {phase}")

    def _via(self, i: int, grip: np.ndarray, obj: np.ndarray, goal: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """Go above the via point, lower onto it (fingers closed), then start the task proper."""
        step = self._via_progress(i, grip, obj)
        if step is None:
            self._set_phase(i, "press" if self.has_button and obj[2] < self.top[2] - 0.1 else "rise")
            return self._act(i, obs, goal)
        via, lowering = step
        if lowering:
            return np.r_[_move(via, grip, self.gain), CLOSE]
        target = via + [0.0, 0.0, 0.06]
        if np.linalg.norm((target - grip)[:2]) < 0.01:
            self._set_phase(i, "via_lower")
        if grip[2] < obj[2] + 0.045 and np.linalg.norm((target - grip)[:2]) > 0.02:
            return np.r_[0.0, 0.0, 1.0, CLOSE]  # clear the object before moving sideways
        return np.r_[_move(target, grip, self.gain), CLOSE]

    def _rotate(self, i: int, grip: np.ndarray, obj: np.ndarray) -> np.ndarray:
        moved = np.linalg.norm(obj - self._memory["last_obj"][i])
        self._memory["last_obj"][i] = obj
        if np.linalg.norm((obj - self.center)[:2]) < 0.12:  # within reach: let the plate stop, then pick
            if moved < 0.002:
                self._set_phase(i, "rise")
            up = np.clip(self.gain * (self.plate_z + 0.1 - grip[2]), -1.0, 1.0)
            return np.r_[0.0, 0.0, up, OPEN]
        # the plate angle follows from where the pocket (and so the object) is
        rel = (obj - self.hinge)[:2]
        a = np.arctan2(rel[1], rel[0])
        near = self.hinge[:2] - 0.22 * np.array([np.cos(a), np.sin(a)])
        normal = np.array([-np.sin(a), np.cos(a)])  # pushing the near end against it turns the plate CCW
        z_push = self.plate_z + 0.015
        if self._in_phase(i) == "to_plate":
            behind = near + 0.06 * normal
            far = np.linalg.norm(grip[:2] - behind) > 0.015
            target = np.r_[behind, z_push + (0.06 if far else 0.0)]
            if not far and abs(grip[2] - z_push) < 0.008:
                self._set_phase(i, "rotate")
            return np.r_[_move(target, grip, self.gain), CLOSE]
        if np.linalg.norm(grip[:2] - near) > 0.1:
            self._set_phase(i, "to_plate")
        return np.r_[_move(np.r_[near - 0.03 * normal, z_push], grip, self.gain * 0.45), CLOSE]


class FetchPushTeacher(ScriptedTeacher):
    """Fetch Push (box or sphere): approach the pre-push point behind the object, lower, push to the goal.

    The push direction is re-planned whenever the object leaves the line between gripper and goal.

    Example:
        >>> import gymnasium as gym
        >>> import tbc.envs
        >>> from tbc.teachers import FetchPushTeacher
        >>> env = gym.make("tbc/FetchPush-v0")
        >>> teacher = FetchPushTeacher(env)
        >>> obs, _ = env.reset(seed=0)
        >>> teacher.act(obs, first=True).shape
        (4,)
    """

    phases = ("above", "lower", "push", "hold")
    gain = 15.0
    push_gain = 8.0
    behind = 0.06
    push_height = 0.0

    def _act(self, i: int, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        grip, obj = obs[0:3], obs[3:6]
        to_goal = (goal - obj)[:2]
        dist = np.linalg.norm(to_goal)
        d = to_goal / max(dist, 1e-6)
        phase = self._in_phase(i)
        pre = np.r_[obj[:2] - self.behind * d, obj[2] + self.push_height]
        if phase == "hold" and dist > 0.03:
            self._set_phase(i, "above")
            phase = "above"
        if phase == "above":
            target = pre + [0, 0, 0.06]
            if np.linalg.norm((target - grip)[:2]) < 0.01:
                self._set_phase(i, "lower")
            if grip[2] < obj[2] + 0.045 and np.linalg.norm((target - grip)[:2]) > 0.02:
                return np.r_[0.0, 0.0, 1.0, 0.0]  # clear the object before moving sideways
            return np.r_[_move(target, grip, self.gain), 0.0]
        if phase == "lower":
            if np.linalg.norm((pre - grip)[:2]) > 0.02:
                self._set_phase(i, "above")
            elif abs(pre[2] - grip[2]) < 0.008:
                self._set_phase(i, "push")
            return np.r_[_move(pre, grip, self.gain), 0.0]
        # push: stay on the line behind the object, advance towards the goal
        rel = (obj - grip)[:2]
        along = rel @ d
        lateral = abs(rel[0] * d[1] - rel[1] * d[0])
        if dist < 0.015:
            self._set_phase(i, "hold")
            return np.r_[_move(np.r_[grip[:2] - 0.01 * d, grip[2]], grip, self.gain), 0.0]
        if along < 0.01 or lateral > 0.02:
            self._set_phase(i, "above")
            return np.r_[0.0, 0.0, 1.0, 0.0]
        step = min(dist, 0.04)
        target = np.r_[obj[:2] - (self.behind - 0.025) * d + step * d, pre[2]]
        gain = self.push_gain if dist > 0.08 else self.push_gain * 0.6
        return np.r_[_move(target, grip, gain), 0.0]
