"""`ScriptedTeacher`: a hand-engineered phase machine usable as a TorchRL policy or on plain gymnasium."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

__all__ = ["ScriptedTeacher"]


class ScriptedTeacher(TensorDictModuleBase):
    """Base class of the scripted teachers: batched over envs, with a per-env phase that resets per episode.

    Subclasses implement :meth:`_act` on numpy arrays. As a TorchRL policy the module reads
    ``observation``, ``desired_goal`` and ``step_count`` (a phase resets where ``step_count == 0``; envs from
    :func:`tbc.envs.make_env` carry a ``StepCounter``) and writes ``action`` and ``teacher_phase``.
    On plain gymnasium use :meth:`act`.

    Args:
        env: A :class:`~tbc.envs.ManipulationEnv` (or a gymnasium wrapper of one) to read the scene
            constants from (table frame, workspace, task geometry).
        noise: Std of Gaussian noise added to the actions (diversity for datasets), clipped to [-1, 1].
        seed: Seed of the noise generator and of the via points.
        via_prob: Share of episodes that first visit a random *via point* near the object (low, beside it)
            before the task proper: proxy data that also covers the states of other tasks (the gripper
            low beside the object, as when pushing). Offsets come from their own generator seeded by
            ``seed``, one draw per episode, so two teachers with the same seed (a twin pair) visit the
            same table-frame offsets. Only teachers with ``supports_via`` accept ``via_prob > 0``.
        touch_prob: Share of episodes that first *touch the table*: the closed gripper is lowered onto a
            random table point (table frame, within ``touch_range`` of the table centre and at least
            ``touch_clearance`` from the object) until the table stops it, stays there ``touch_dwell``
            steps, then the task proper starts. Proxy data for the contact heights of pressing (the
            button task): twin teachers touch the same table point, each at its own contact height.
            Points come from a third generator seeded by ``seed``, drawn only when ``touch_prob > 0``
            (datasets without touches are unchanged); a touching episode visits no via point.
        press_dwell: Button task: steps the teacher keeps pressing after the object appeared (default 0:
            it leaves at once). A translated student lags its teacher by a few steps; a short press
            leaves it no time to follow.
        press_lift: Button task (Fetch teacher): after the press and its dwell, first lift the closed
            gripper straight up to this height above the table [m] (default 0: go on at once). A student
            with wide grippers that opens them at the button pushes away the object that has just appeared
            beside it.
        via_body: Which body visits a via point: ``"default"`` (the grasp point: Fetch's gripper, the
            YuMi's grasp centre, the Hand's leading rake fingertip) or ``"pusher"`` (the body that would
            push from the via point towards the object: for the YuMi the gripper that leads along that
            direction, its grasp centre then half the gap further back; the others as by default).

    Example:
        >>> import gymnasium as gym
        >>> import tbc.envs
        >>> from tbc.teachers import make_teacher
        >>> env = gym.make("tbc/FetchPush-v0")
        >>> teacher = make_teacher(env)
        >>> obs, _ = env.reset(seed=0)
        >>> action = teacher.act(obs, first=True)
        >>> action.shape
        (4,)
    """

    phases: tuple[str, ...] = ()
    #: whether the subclass implements the via-point phase (``via_prob > 0``)
    supports_via = False
    #: whether the via-point phase also implements touches of the table (``touch_prob > 0``)
    supports_touch = True
    #: whether the subclass lifts off the button before its Pick & Place (``press_lift > 0``)
    supports_press_lift = False
    #: via points: horizontal distance from the object centre [m] and height above it [m]
    via_distance = (0.035, 0.09)
    via_height = (0.0, 0.03)
    via_max_steps = 20
    #: touches: table-frame half-width of the square they are drawn in [m], least distance from the object
    #: [m], target depth below the table top [m] (the table stops the gripper), steps kept at contact
    touch_range = 0.12
    touch_clearance = 0.07
    touch_depth = 0.015
    touch_dwell = 3
    in_keys = ["observation", "desired_goal", "step_count"]
    out_keys = ["action", "teacher_phase"]

    def __init__(self, env: Any, *, noise: float = 0.0, seed: int | None = None, via_prob: float = 0.0,
                 touch_prob: float = 0.0, press_dwell: int = 0, press_lift: float = 0.0,
                 via_body: str = "default") -> None:
        super().__init__()
        if noise < 0:
            raise ValueError(f"noise must be >= 0, got {noise!r}")
        if isinstance(via_prob, bool) or not isinstance(via_prob, (int, float)) or not 0.0 <= via_prob <= 1.0:
            raise ValueError(f"via_prob must be a number in [0, 1], got {via_prob!r}")
        if via_prob > 0 and not self.supports_via:
            raise ValueError(f"{type(self).__name__} has no via-point phase: via_prob must be 0, got {via_prob!r}")
        if isinstance(touch_prob, bool) or not isinstance(touch_prob, (int, float)) or not 0.0 <= touch_prob <= 1.0:
            raise ValueError(f"touch_prob must be a number in [0, 1], got {touch_prob!r}")
        if touch_prob > 0 and not (self.supports_via and self.supports_touch):
            raise ValueError(f"{type(self).__name__} has no touch phase: touch_prob must be 0, got {touch_prob!r}")
        u = getattr(env, "unwrapped", env)
        self.robot, self.task = u.robot, u.task
        self.top = np.asarray(u.robot.table_top_center, dtype=np.float64)
        self.action_dim = int(u.robot.action_dim)
        self.noise = float(noise)
        self._rng = np.random.default_rng(seed)
        if via_body not in ("default", "pusher"):
            raise ValueError(f"via_body must be 'default' or 'pusher', got {via_body!r}")
        self.via_body = via_body
        self.via_prob = float(via_prob)
        self._via_rng = np.random.default_rng(None if seed is None else [int(seed), 0x7669])
        self.touch_prob = float(touch_prob)
        if isinstance(press_dwell, bool) or not isinstance(press_dwell, int) or press_dwell < 0:
            raise ValueError(f"press_dwell must be an int >= 0, got {press_dwell!r}")
        self.press_dwell = press_dwell
        if isinstance(press_lift, bool) or not isinstance(press_lift, (int, float)) or not 0.0 <= press_lift <= 0.3:
            raise ValueError(f"press_lift must be a height in [0, 0.3] m, got {press_lift!r}")
        if press_lift > 0 and not self.supports_press_lift:
            raise ValueError(f"{type(self).__name__} has no lift after the press: press_lift must be 0, got {press_lift!r}")
        self.press_lift = float(press_lift)
        self._touch_rng = np.random.default_rng(None if seed is None else [int(seed), 0x746F7563])
        self._phase = np.zeros(0, dtype=np.int64)
        self._memory: dict[str, np.ndarray] = {}

    # -- numpy API ---------------------------------------------------------------------------
    def act(self, obs: dict[str, np.ndarray], first: bool | np.ndarray = False) -> np.ndarray:
        """Actions for one observation dict (or a batch of them); ``first`` marks episode starts."""
        o = np.asarray(obs["observation"], dtype=np.float64)
        g = np.asarray(obs["desired_goal"], dtype=np.float64)
        single = o.ndim == 1
        o2, g2 = np.atleast_2d(o), np.atleast_2d(g)
        first = np.broadcast_to(np.asarray(first, dtype=bool), (o2.shape[0],))
        a, _ = self.step_batch(o2, g2, first)
        return a[0] if single else a

    def step_batch(self, obs: np.ndarray, goal: np.ndarray, first: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Batched step: (actions [B, A], phase ids [B])."""
        b = obs.shape[0]
        if self._phase.shape[0] != b:
            self._phase = np.zeros(b, dtype=np.int64)
            self._memory = {}
            first = np.ones(b, dtype=bool)
        if first.any():
            self._phase[first] = 0
            self._draw_via(first, obs)
            self._reset_memory(first, obs, goal)
        actions = np.zeros((b, self.action_dim))
        for i in range(b):
            actions[i] = self._act(i, obs[i], goal[i])
        if self.noise:
            actions += self._rng.normal(0.0, self.noise, size=actions.shape)
        return np.clip(actions, -1.0, 1.0), self._phase.copy()

    def phase_name(self, phase_id: int) -> str:
        """Name of a phase id."""
        return self.phases[phase_id]

    def phase(self, i: int = 0) -> str:
        """Name of the phase env ``i`` is in now (after the last :meth:`act`)."""
        return self.phases[int(self._phase[i])]

    # -- TorchRL API -------------------------------------------------------------------------
    def forward(self, td: TensorDictBase) -> TensorDictBase:
        obs = td.get("observation")
        shape = obs.shape[:-1]
        o = obs.reshape(-1, obs.shape[-1]).detach().cpu().numpy().astype(np.float64)
        g = td.get("desired_goal").reshape(-1, 3).detach().cpu().numpy().astype(np.float64)
        sc = td.get("step_count", None)
        first = np.zeros(o.shape[0], dtype=bool) if sc is None else (sc.reshape(-1).cpu().numpy() == 0)
        a, phase = self.step_batch(o, g, first)
        td.set("action", torch.as_tensor(a, dtype=obs.dtype, device=obs.device).reshape(*shape, self.action_dim))
        td.set("teacher_phase", torch.as_tensor(phase, device=obs.device).reshape(shape))
        return td

    def _draw_via(self, mask: np.ndarray, obs: np.ndarray) -> None:
        """Per new episode: whether it visits a via point (or touches the table), and the point's offset."""
        b = mask.shape[0]
        if "via" not in self._memory:
            self._memory["via"] = np.zeros((b, 3))
            self._memory["via_on"] = np.zeros(b, dtype=bool)
            self._memory["touch_on"] = np.zeros(b, dtype=bool)
            self._memory["touch_z"] = np.zeros(b)
            self._memory["touch_point"] = np.zeros((b, 3))
            self._memory["touch_still"] = np.zeros(b, dtype=np.int64)
        self._memory["touch_on"][mask] = False
        self._memory["touch_still"][mask] = 0
        if not self.via_prob:
            self._memory["via_on"][mask] = False
        else:
            for i in np.flatnonzero(mask):  # always four draws per episode: twin teachers stay in step
                u, angle, dist, height = self._via_rng.random(4)
                lo, hi = self.via_distance
                zlo, zhi = self.via_height
                r = lo + (hi - lo) * dist
                self._memory["via_on"][i] = u < self.via_prob
                self._memory["via"][i] = [r * np.cos(2 * np.pi * angle), r * np.sin(2 * np.pi * angle),
                                          zlo + (zhi - zlo) * height]
        if self.touch_prob:
            for i in np.flatnonzero(mask):
                self._draw_touch(i, self._object_position(obs[i]))

    def _draw_touch(self, i: int, obj: np.ndarray) -> None:
        """Env ``i``'s touch: whether it happens, and a table point at least ``touch_clearance`` from the object."""
        obj_xy = (obj - self.top)[:2]
        on = bool(self._touch_rng.random() < self.touch_prob)
        xy = None
        for _ in range(32):  # always 1 + 64 draws per episode: twin teachers stay in step
            cand = (2.0 * self._touch_rng.random(2) - 1.0) * self.touch_range
            if xy is None and np.linalg.norm(cand - obj_xy) >= self.touch_clearance:
                xy = cand
        if not on or xy is None:
            return
        self._memory["touch_on"][i] = self._memory["via_on"][i] = True
        self._memory["touch_point"][i] = np.r_[self.top[:2] + xy, self.top[2] - self.touch_depth]
        self._memory["touch_z"][i] = np.inf

    def _object_position(self, obs: np.ndarray) -> np.ndarray:
        """World position of the object in one observation (override where it is not at ``obs[3:6]``)."""
        return obs[3:6]

    def via_target(self, i: int, obj: np.ndarray) -> np.ndarray | None:
        """Env ``i``'s via point (world frame; for a touch, the table point) if its episode visits one, else ``None``."""
        if not self._memory.get("via_on", np.zeros(i + 1, dtype=bool))[i]:
            return None
        if self._memory["touch_on"][i]:
            return self._memory["touch_point"][i].copy()
        return obj + self._memory["via"][i]

    def _via_progress(self, i: int, pos: np.ndarray, obj: np.ndarray) -> tuple[np.ndarray, bool] | None:
        """One step of env ``i``'s via-point visit: ``(via point, lowering)``, or ``None`` once it is over.

        The visit ends when the lowered gripper (``pos``) is at the point's height, or after ``via_max_steps``;
        a touch ends once the gripper has stopped sinking (the table holds it) for ``touch_dwell`` steps.
        """
        via = self.via_target(i, obj)
        mem = self._memory
        mem["count"][i] += 1
        lowering = self._in_phase(i) == "via_lower"
        touch = bool(mem["touch_on"][i])
        if touch:
            if lowering:
                sinking = mem["touch_z"][i] - pos[2] > 0.002 or pos[2] > self.top[2] + 0.04
                mem["touch_z"][i] = pos[2]
                mem["touch_still"][i] = 0 if sinking else mem["touch_still"][i] + 1
            done = lowering and mem["touch_still"][i] >= self.touch_dwell
            if done or mem["count"][i] > self.via_max_steps + self.touch_dwell:
                mem["count"][i] = 0
                mem["via_on"][i] = mem["touch_on"][i] = False
                return None
            return via, lowering
        if lowering and abs(via[2] - pos[2]) < 0.008 or mem["count"][i] > self.via_max_steps:
            mem["count"][i] = 0
            mem["via_on"][i] = False
            return None
        return via, lowering

    # -- for subclasses ----------------------------------------------------------------------
    def _pressing_on(self, i: int) -> bool:
        """Button task, once the object appeared: whether env ``i`` keeps pressing (``press_dwell``).

        Counts the steps in ``_memory["count"]``; the caller resets it when it leaves the press phase.
        """
        count = self._memory["count"]
        if count[i] < self.press_dwell:
            count[i] += 1
            return True
        return False

    def _reset_memory(self, mask: np.ndarray, obs: np.ndarray, goal: np.ndarray) -> None:
        """Clear per-env memory where ``mask`` (override to store more than the phase)."""

    def _act(self, i: int, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _set_phase(self, i: int, name: str) -> None:
        self._phase[i] = self.phases.index(name)

    def _in_phase(self, i: int) -> str:
        return self.phases[self._phase[i]]
