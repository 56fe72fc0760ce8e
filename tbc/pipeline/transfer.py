"""Translated teacher episodes: teacher acts, CrossDecode translates, the student's tracker follows.

Used for zero-shot transfer (how often the tracked student succeeds) and for TBC demonstrations (the
successful tracked student episodes, with the student env steps they cost).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict

__all__ = ["TranslatedEpisode", "Translator", "build_translator"]


@dataclass
class TranslatedEpisode:
    """One student episode driven by a translated teacher.

    Attributes:
        success: Student success at the last step.
        success_any: Student success at any step.
        steps: Student env steps.
        transitions: TorchRL-style transitions ``[T]`` (``observation``, ``desired_goal``,
            ``achieved_goal``, ``action``, ``next/...``) ready for a HER buffer.
        min_grip_object_distance: Closest approach of the student's grasp point to the object.
        teacher_phases: The scripted teacher's phase at each student step (empty for a teacher without
            phases).
        retries: How often the teacher's object was moved to the student's (``retry`` of :class:`Translator`).
    """

    success: bool
    steps: int
    transitions: TensorDict
    min_grip_object_distance: float
    success_any: bool = False
    teacher_phases: list[str] = field(default_factory=list)
    retries: int = 0


class Translator:
    """Run a teacher on a task and have the student track the cross-decoded states, step for step.

    Args:
        teacher_env: Teacher gymnasium env (tbc id).
        teacher: Its scripted teacher (:func:`tbc.teachers.make_teacher`).
        student_env: Student gymnasium env.
        cross_decode: A :class:`~tbc.transforms.CrossDecode` (teacher -> student) with the tracker's parts.
        tracker: A tracking controller (:mod:`tbc.controllers.tracking`); one with ``feedforward > 0`` also
            gets a step of its position target under ``<position_key>_step`` (see ``feedforward_source``).
        anchor: ``None`` (the thesis: track the decoded positions as they are) or ``(rel_key, position_keys)``
            for **object-anchored** translation: the decoded grasp point is replaced by the teacher's real
            object position (table frame, so the same in both scenes) minus the decoded ``object - grasp``
            vector (``rel_key``, a part of ``cross_decode``), and every position part in ``position_keys``
            moves with it. The shared space then only has to carry where the gripper is *relative to the
            object*; where the object is comes from the teacher's simulator, exactly.
        hold: ``None`` (the thesis: follow the teacher to the end) or ``(phases, target_keys)``: while the
            teacher is in one of ``phases`` (its scripted "task done, stay" phase), the student keeps the
            targets ``target_keys`` of the last step before, instead of following the teacher's backing
            off, which drags an object the student pinches or pushes away from the goal again.
        parked_at_start: For tasks whose object waits parked out of reach until something happens (the
            button task): while the teacher's object is parked, the translation (encoder input and anchor)
            sees it at the pose where it will appear, the episode's start pose, known to both simulators.
            A parked object (0.1 m under the table) lies far outside the proxy data the shared space
            learnt from; the teacher itself still acts on its real observation. An object-anchored
            translation (``anchor``) is anchored only once the *student's* object is out: until then the
            decoded positions are tracked as they are (the task is the button, not the object).
        blocked: ``None`` or ``(phases, position_keys)``: while the teacher is in one of ``phases``, the
            part of its commanded motion that its scene blocked this step (commanded grasp-point
            displacement minus the displacement it made: a surface it presses on) is added to the
            student's position targets. A translated *state* at a contact tells the student where the
            teacher is, not that it pushes; a P-controller tracking it stops short of the surface. Needs
            a teacher robot whose actions are Cartesian displacements
            (:meth:`~tbc.envs.robot.Robot.commanded_displacement`).
        feedforward_source: What a feed-forward tracker gets as its target's step: ``"target"``, the change
            of its (decoded, anchored, held) position target since the previous step; or ``"teacher"``, the
            displacement the teacher's grip point made in its last env step (a vector, the same in both
            scenes), which a translation does not blur. Zero on the first step, once the teacher is done and
            while the targets are held.
        retry: Close the loop once the teacher is done: whenever the teacher is in its ``"hold"`` phase while
            the student's object is not within the student env's ``distance_threshold`` of its goal, the
            teacher's object is moved (table-frame x and y; its height and orientation kept) to where the
            student's object is, so the scripted teacher plans and demonstrates the correction, which the
            student then tracks. The teacher acts on the student's outcome, not on its own: off by default
            (the thesis runs the two simulators independently); needs a teacher with a ``"hold"`` phase.
        sync_object: Close the loop on every step: before the teacher acts (from its second step on), its
            object is moved to the student's object's table-frame x and y (its height and orientation kept, its
            velocity zeroed), so that the scripted teacher always plans for the object the student has, and the
            object-anchored target (``anchor``) sits on the student's object. The teacher's arm keeps its own
            simulation. Like ``retry``, the teacher acts on the student's state; with both on, ``retry`` hardly
            ever fires (the teacher's object already is the student's when it holds). Off by default (the thesis
            runs the two simulators independently).
        pusher_gap: ``None`` (the decoded grippers, the thesis) or a gap in metres, for a YuMi-constrained
            student on push tasks: one gripper goes on the decoded grasp point (where a one-fingered pusher
            such as Fetch's gripper is) and the other ``pusher_gap`` m away along y, on the side towards which
            the object has to move in y (chosen once per episode from the student's start and goal). The
            grasp centre lies ``pusher_gap / 2`` beside the decoded one.

    Example:
        See :func:`build_translator`.
    """

    def __init__(self, teacher_env: Any, teacher: Any, student_env: Any, cross_decode: Any, tracker: Any,
                 anchor: tuple[str, tuple[str, ...]] | None = None,
                 hold: tuple[tuple[str, ...], tuple[str, ...]] | None = None,
                 parked_at_start: bool = False,
                 blocked: tuple[tuple[str, ...], tuple[str, ...]] | None = None,
                 feedforward_source: str = "target", retry: bool = False,
                 pusher_gap: float | None = None, sync_object: bool = False) -> None:
        if feedforward_source not in ("target", "teacher"):
            raise ValueError(f"feedforward_source must be 'target' or 'teacher', got {feedforward_source!r}")
        self.feedforward_source = feedforward_source
        self.teacher_env, self.teacher = teacher_env, teacher
        self.student_env, self.cross_decode, self.tracker = student_env, cross_decode, tracker
        if anchor is not None:
            rel_key, position_keys = anchor
            missing = [k for k in (rel_key, *position_keys) if k not in cross_decode.parts]
            if missing:
                raise ValueError(f"anchor needs the CrossDecode parts {missing}; it has {sorted(cross_decode.parts)}")
        self.anchor = anchor
        if hold is not None:
            _check_phase_option("hold", hold, teacher, cross_decode)
        self.hold = hold
        if parked_at_start and not hasattr(teacher_env.unwrapped.task, "start_pose"):
            raise ValueError(f"parked_at_start needs a task that parks its object (with start_pose()); "
                             f"{type(teacher_env.unwrapped.task).__name__} has none")
        self.parked_at_start = bool(parked_at_start)
        if blocked is not None:
            _check_phase_option("blocked", blocked, teacher, cross_decode)
            t_robot = teacher_env.unwrapped.robot
            if t_robot.commanded_displacement(np.zeros(t_robot.action_dim)) is None:
                raise ValueError(f"blocked needs a teacher whose actions are Cartesian displacements; "
                                 f"{type(t_robot).__name__} has no commanded_displacement")
        self.blocked = blocked
        if retry and "hold" not in getattr(teacher, "phases", ()):
            raise ValueError(f"retry needs a teacher with a 'hold' phase; {type(teacher).__name__} has "
                             f"{list(getattr(teacher, 'phases', ()))}")
        self.retry = bool(retry)
        if not isinstance(sync_object, bool):
            raise TypeError(f"sync_object must be a bool, got {type(sync_object).__name__}")
        self.sync_object = sync_object
        if pusher_gap is not None:
            from tbc.controllers.diff_ik import GAP_RANGE

            if student_env.unwrapped.robot.name != "YumiConstrained":
                raise ValueError(f"pusher_gap is an option of YumiConstrained students, not of "
                                 f"{student_env.unwrapped.robot.name!r}")
            if isinstance(pusher_gap, bool) or not (isinstance(pusher_gap, (int, float))
                                                    and GAP_RANGE[0] <= pusher_gap <= GAP_RANGE[1]):
                raise ValueError(f"pusher_gap must be None or a gap in {GAP_RANGE} m, got {pusher_gap!r}")
        self.pusher_gap = None if pusher_gap is None else float(pusher_gap)

    def _parked(self, env: Any) -> bool:
        """Whether ``parked_at_start`` is on and the object of ``env`` (teacher or student) still waits parked."""
        return self.parked_at_start and not env.unwrapped.task.pressed

    def _translation_view(self, t_obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The teacher observation the translation sees (the parked object shown at its start pose)."""
        u = self.teacher_env.unwrapped
        if not self._parked(self.teacher_env):
            return t_obs
        from gymnasium_robotics.utils.rotations import quat2euler

        from tbc.envs.robot import ObjectState

        pos_table, quat = u.task.start_pose()
        pos = u.robot.to_world(pos_table)
        state = ObjectState(pos=pos, euler=quat2euler(quat), velp=np.zeros(3), velr=np.zeros(3))
        view = dict(t_obs)
        view["observation"] = u.robot.observe(u.model, u.data, state).astype(t_obs["observation"].dtype)
        view["achieved_goal"] = pos.astype(t_obs["achieved_goal"].dtype)
        return view

    @torch.no_grad()
    def run(self, seed: int, spec: Any = None, observer: Any = None) -> TranslatedEpisode:
        """One translated episode; the task spec is sampled from the student's distribution by ``seed``.

        ``observer``, if given, is called with no arguments after every student step (e.g. to render both
        scenes); it must not change either simulation.
        """
        s_env, t_env = self.student_env, self.teacher_env
        if spec is None:
            u = s_env.unwrapped
            spec = u.task.sample_spec(np.random.default_rng(seed), u.robot)
        t_obs, _ = t_env.reset(seed=seed, options={"task": spec})
        s_obs, _ = s_env.reset(seed=seed, options={"task": spec})
        rows, first, t_done, s_done, closest = [], True, False, False, np.inf
        robot = s_env.unwrapped.robot
        info = {"is_success": 0.0}
        any_success = False
        phases: list[str] = []
        has_phases = hasattr(self.teacher, "phase") and bool(getattr(self.teacher, "phases", ()))
        held: dict[str, torch.Tensor] | None = None  # targets kept while the teacher holds
        previous: dict[str, torch.Tensor] | None = None
        last_target: torch.Tensor | None = None  # the tracker's position target of the last step
        retries = 0
        side = 1.0 if s_obs["desired_goal"][1] >= s_obs["achieved_goal"][1] else -1.0  # pusher_gap's side
        while not s_done:
            # the teacher moves first; the student tracks the translation of the state it reached
            residual, t_moved = None, None
            if not t_done:
                tu = t_env.unwrapped
                t_grip = tu.robot.grip_pos(tu.data).copy()
                if self.retry and not first and self.teacher.phase(0) == "hold" and self._student_off(s_obs):
                    t_obs, retries = self._move_teacher_object(s_obs), retries + 1
                elif self.sync_object and not first:
                    t_obs = self._move_teacher_object(s_obs)
                t_action = self.teacher.act(t_obs, first=first)
                t_obs, _, t_term, t_trunc, _ = t_env.step(t_action)
                t_done = t_term or t_trunc
                t_moved = tu.robot.grip_pos(tu.data) - t_grip
                if self.blocked is not None:
                    # a vector: the scenes' table frames differ by a translation only
                    residual = t_grip + tu.robot.commanded_displacement(t_action) - tu.robot.grip_pos(tu.data)
            t_view = self._translation_view(t_obs)
            td_t = TensorDict({k: torch.as_tensor(v).unsqueeze(0) for k, v in t_view.items()}, [1])
            self.cross_decode(td_t)
            td_s = TensorDict({k: torch.as_tensor(v).unsqueeze(0) for k, v in s_obs.items()}, [1])
            for key in self.cross_decode.parts:
                td_s.set(key, td_t.get(key))
            if self.anchor is not None and not self._parked(self.student_env):
                self._anchor_on_teacher_object(td_s, t_view)
            phase = self.teacher.phase(0) if has_phases else None
            if phase is not None:
                phases.append(phase)
            if residual is not None and phase in self.blocked[0]:
                push = torch.as_tensor(residual, dtype=torch.float32)
                for key in self.blocked[1]:
                    td_s.set(key, td_s.get(key) + push)
            if self.hold is not None:
                hold_phases, keys = self.hold
                if phase in hold_phases:
                    held = held if held is not None else (previous or {k: td_s.get(k).clone() for k in keys})
                    for key in keys:
                        td_s.set(key, held[key])
                else:
                    held = None
                previous = {k: td_s.get(k).clone() for k in keys}
            if getattr(self.tracker, "feedforward", 0.0):
                # the target's change since the last step, for the tracker's velocity feed-forward
                target = td_s.get(self.tracker.position_key).clone()
                if self.feedforward_source == "teacher":
                    still = t_moved is None or (self.hold is not None and phase in self.hold[0]) or last_target is None
                    step = torch.zeros_like(target) if still else torch.as_tensor(t_moved, dtype=target.dtype).expand_as(target)
                else:
                    step = torch.zeros_like(target) if last_target is None else target - last_target
                td_s.set(self.tracker.step_key, step)
                last_target = target
            if self.pusher_gap is not None:
                self._place_pusher(td_s, side)
            action = self.tracker(td_s)["action"][0].numpy().astype(np.float32)
            next_obs, reward, s_term, s_trunc, info = s_env.step(action)
            closest = min(closest, float(np.linalg.norm(robot.grip_pos(s_env.unwrapped.data) - next_obs["achieved_goal"])))
            s_done = s_term or s_trunc
            any_success = any_success or bool(info["is_success"])
            rows.append((s_obs, action, reward, next_obs, bool(s_term), bool(s_done)))
            s_obs, first = next_obs, False
            if observer is not None:
                observer()
        return TranslatedEpisode(bool(info["is_success"]), len(rows), _to_transitions(rows), closest, any_success,
                                 phases, retries)

    def _place_pusher(self, td_s: TensorDict, side: float) -> None:
        """``pusher_gap``: one gripper on the decoded grasp point, the other ``pusher_gap`` beside it along y."""
        from tbc.controllers.diff_ik import pusher_gripper_targets

        point = td_s.get("target_grasp_centre")[0].numpy().astype(np.float64)
        centre, left, right = pusher_gripper_targets(point, self.pusher_gap, side)
        for key, value in (("target_grasp_centre", centre), ("target_left", left), ("target_right", right)):
            td_s.set(key, torch.as_tensor(value, dtype=torch.float32).reshape(1, 3))

    def _student_off(self, s_obs: dict[str, np.ndarray]) -> bool:
        """Whether the student's object is outside its env's success radius of the goal."""
        gap = np.linalg.norm(np.asarray(s_obs["achieved_goal"]) - np.asarray(s_obs["desired_goal"]))
        return bool(gap > self.student_env.unwrapped.distance_threshold)

    def _move_teacher_object(self, s_obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The teacher's object to the student's object's table-frame x, y (``retry``, ``sync_object``).

        Returns the new teacher observation.
        """
        tu, su = self.teacher_env.unwrapped, self.student_env.unwrapped
        pos = tu.robot.to_table(tu.task.object_state(tu.data).pos)
        pos[:2] = su.robot.to_table(np.asarray(s_obs["achieved_goal"], dtype=np.float64))[:2]
        return tu.move_object(pos)

    def _anchor_on_teacher_object(self, td_s: TensorDict, t_obs: dict[str, np.ndarray]) -> None:
        rel_key, position_keys = self.anchor
        t_robot, s_robot = self.teacher_env.unwrapped.robot, self.student_env.unwrapped.robot
        obj = torch.as_tensor(s_robot.to_world(t_robot.to_table(t_obs["achieved_goal"])), dtype=torch.float32)
        grasp = obj - td_s.get(rel_key)[0]
        shift = grasp - td_s.get(position_keys[0])[0]
        for key in position_keys:
            td_s.set(key, td_s.get(key) + shift)

    def zero_shot(self, seeds: range | list[int]) -> dict[str, float]:
        """Success rates (last step, any step) and mean closest approach of translated episodes over ``seeds``."""
        eps = [self.run(s) for s in seeds]
        return {"success": float(np.mean([e.success for e in eps])),
                "success_any": float(np.mean([e.success_any for e in eps])),
                "min_grip_object_distance": float(np.mean([e.min_grip_object_distance for e in eps]))}


def _check_phase_option(name: str, option: tuple, teacher: Any, cross_decode: Any) -> None:
    """Validate a ``(teacher phases, CrossDecode parts)`` option of :class:`Translator` (``hold``, ``blocked``)."""
    phases, keys = option
    unknown = [p for p in phases if p not in getattr(teacher, "phases", ())]
    if unknown:
        raise ValueError(f"{name} phases {unknown} are not phases of {type(teacher).__name__}: "
                         f"{getattr(teacher, 'phases', ())}")
    missing = [k for k in keys if k not in cross_decode.parts]
    if missing:
        raise ValueError(f"{name} needs the CrossDecode parts {missing}; it has {sorted(cross_decode.parts)}")


def _to_transitions(rows: list) -> TensorDict:
    def stack(key, which):
        return torch.as_tensor(np.stack([r[which][key] for r in rows]))

    n = len(rows)
    return TensorDict({
        "observation": stack("observation", 0), "desired_goal": stack("desired_goal", 0),
        "achieved_goal": stack("achieved_goal", 0),
        "action": torch.as_tensor(np.stack([r[1] for r in rows])),
        "next": {
            "observation": stack("observation", 3), "desired_goal": stack("desired_goal", 3),
            "achieved_goal": stack("achieved_goal", 3),
            "reward": torch.as_tensor([[r[2]] for r in rows], dtype=torch.float32),
            "terminated": torch.as_tensor([[r[4]] for r in rows]),
            "done": torch.as_tensor([[r[5]] for r in rows]),
            "truncated": torch.as_tensor([[r[5] and not r[4]] for r in rows]),
        },
    }, [n])


def build_translator(teacher_id: str, student_id: str, model: Any, *, gain: float | None = None,
                     anchor: bool = False, hold: bool = False, squeeze_below: float | None = None,
                     parked_at_start: bool = False, press_dwell: int = 0, press_lift: float = 0.0,
                     blocked_phases: tuple[str, ...] = (), feedforward: float = 0.0,
                     feedforward_source: str = "target", retry: bool = False,
                     pusher_gap: float | None = None, sync_object: bool = False) -> Translator:
    """A :class:`Translator` for two env ids and a trained paired autoencoder (teacher = robot a).

    ``gain`` overrides the tracking controller's default gain; ``anchor=True`` makes the translation
    object-anchored; ``hold=True`` keeps the student's targets while the teacher is in its ``"hold"``
    phase (see :class:`Translator`); ``squeeze_below`` (metres, YuMi-constrained students only) makes the
    tracker squeeze whenever the decoded gap is below it (see
    :class:`~tbc.controllers.tracking.YumiConstrainedTracker`); ``parked_at_start`` shows the translation a
    parked object at its start pose (see :class:`Translator`); ``press_dwell`` makes the teacher keep
    pressing the button that many steps after its object appeared and ``press_lift`` makes it lift off the
    button that high before the Pick & Place (see :class:`~tbc.teachers.ScriptedTeacher`);
    ``blocked_phases`` (e.g. ``("press",)``) adds the blocked part of the teacher's command to the student's
    position targets in those phases (``blocked`` of :class:`Translator`); ``feedforward`` adds that
    many times the position target's last step to the tracker's command (velocity feed-forward, see
    :class:`~tbc.controllers.tracking.YumiConstrainedTracker`; 0: the thesis' P-controller), that step taken
    from ``feedforward_source`` (``"target"`` or ``"teacher"``, see :class:`Translator`); ``retry=True`` has the
    teacher demonstrate a correction when it is done and the student is not, ``sync_object=True`` moves the
    teacher's object to the student's before every teacher step, and ``pusher_gap`` has a YuMi-constrained student
    push with one gripper (all three: see :class:`Translator`).

    Example:
        >>> import torch
        >>> from tbc.models import PairedAutoencoder
        >>> from tbc.pipeline import build_translator
        >>> ae = PairedAutoencoder(28, 28)
        >>> _ = ae.fit_scalers(torch.randn(50, 28), torch.randn(50, 28))
        >>> tr = build_translator("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0", ae)
        >>> ep = tr.run(seed=0)
        >>> ep.steps, ep.transitions["action"].shape
        (50, torch.Size([50, 4]))
    """
    import gymnasium as gym

    import tbc.envs  # noqa: F401
    from tbc.controllers.tracking import (
        FetchTracker,
        YumiConstrainedTracker,
        object_anchor_parts,
        tracker_parts,
    )
    from tbc.teachers import make_teacher
    from tbc.transforms import CrossDecode

    teacher_env, student_env = gym.make(teacher_id), gym.make(student_id)
    robot = student_env.unwrapped.robot.name
    trackers = {"Fetch": FetchTracker, "YumiConstrained": YumiConstrainedTracker}
    if robot not in trackers:
        raise ValueError(f"no tracking controller for student robot {robot!r}; available: {sorted(trackers)}")
    parts, anchor_spec = tracker_parts(robot), None
    if anchor:
        rel, position_keys = object_anchor_parts(robot)
        parts["target_object_rel"] = rel
        anchor_spec = ("target_object_rel", position_keys)
    decode = CrossDecode(model, parts=parts)
    kwargs: dict[str, Any] = {} if gain is None else {"gain": gain}
    if feedforward:
        kwargs["feedforward"] = feedforward
    if squeeze_below is not None:
        if robot != "YumiConstrained":
            raise ValueError(f"squeeze_below is an option of the YumiConstrained tracker, not of {robot!r}")
        kwargs["squeeze_below"] = squeeze_below
    tracker = trackers[robot](**kwargs)
    teacher = make_teacher(teacher_env, **({"press_dwell": press_dwell} if press_dwell else {}),
                           **({"press_lift": press_lift} if press_lift else {}))
    hold_spec = (("hold",), tuple(tracker_parts(robot))) if hold else None
    blocked_spec = (tuple(blocked_phases), object_anchor_parts(robot)[1]) if blocked_phases else None
    return Translator(teacher_env, teacher, student_env, decode, tracker, anchor=anchor_spec, hold=hold_spec,
                      parked_at_start=parked_at_start, blocked=blocked_spec, feedforward_source=feedforward_source,
                      retry=retry, pusher_gap=pusher_gap, sync_object=sync_object)
