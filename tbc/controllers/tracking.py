"""Tracking controllers: follow cross-decoded student target states with the student's own actions."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

__all__ = ["FetchTracker", "YumiConstrainedTracker", "object_anchor_parts", "tracker_parts"]

# Slices of each student's observation that its tracker follows (observation layouts of tbc.envs).
_PARTS = {
    "Fetch": {"target_grip": (0, 3), "target_fingers": (9, 11)},
    "YumiConstrained": {"target_grasp_centre": (0, 3), "target_left": (6, 9), "target_right": (9, 12)},
}


# Per student: the tracker parts that are positions (moved together when a translation is anchored on the
# teacher's object, see tbc.pipeline.Translator); where "object position - grasp point" sits in each robot's
# observation is the robot class's ``object_offset`` (tbc.envs.registry.object_offset_slice).
_POSITION_PARTS = {"Fetch": ("target_grip",),
                   "YumiConstrained": ("target_grasp_centre", "target_left", "target_right")}


def object_anchor_parts(robot: str) -> tuple[tuple[int, int], tuple[str, ...]]:
    """``(slice of object - grasp point, position parts)`` of a student, for object-anchored translation.

    Example:
        >>> from tbc.controllers.tracking import object_anchor_parts
        >>> object_anchor_parts("YumiConstrained")
        ((24, 27), ('target_grasp_centre', 'target_left', 'target_right'))
    """
    if robot not in _POSITION_PARTS:
        raise ValueError(f"no tracking controller for robot {robot!r}; available: {sorted(_POSITION_PARTS)}")
    from tbc.envs.registry import object_offset_slice

    return object_offset_slice(robot), _POSITION_PARTS[robot]


def tracker_parts(robot: str) -> dict[str, tuple[int, int]]:
    """The ``parts`` argument of :class:`~tbc.transforms.CrossDecode` that a robot's tracker reads.

    Example:
        >>> from tbc.controllers.tracking import tracker_parts
        >>> tracker_parts("YumiConstrained")["target_grasp_centre"]
        (0, 3)
    """
    if robot not in _PARTS:
        raise ValueError(f"no tracking controller for robot {robot!r}; available: {sorted(_PARTS)}")
    return dict(_PARTS[robot])


class _Tracker(TensorDictModuleBase):
    #: The decoded position part the proportional term follows (set by each tracker).
    position_key: str = ""

    def __init__(self, gain: float, feedforward: float = 0.0) -> None:
        super().__init__()
        if not gain > 0:
            raise ValueError(f"gain must be > 0, got {gain!r}")
        if isinstance(feedforward, bool) or not (isinstance(feedforward, (int, float)) and feedforward >= 0):
            raise ValueError(f"feedforward must be a number >= 0, got {feedforward!r}")
        self.gain = float(gain)
        self.feedforward = float(feedforward)
        if self.feedforward:
            self.in_keys = [*self.in_keys, self.step_key]

    @property
    def step_key(self) -> str:
        """Key of the target's change since the previous step, read when ``feedforward > 0``."""
        return f"{self.position_key}_step"

    def _feedforward(self, td: TensorDictBase, pos_scale: float) -> torch.Tensor | float:
        """``feedforward x`` (the target's last step) in action units; 0 when off."""
        if not self.feedforward:
            return 0.0
        step = td.get(self.step_key, None)
        if step is None:
            raise KeyError(f"{type(self).__name__}(feedforward={self.feedforward}) reads {self.step_key!r} (the "
                           f"target's change since the previous step; tbc.pipeline.Translator writes it), "
                           f"which the input lacks")
        return self.feedforward * step / pos_scale


class YumiConstrainedTracker(_Tracker):
    """Cartesian P-controller of the constrained YuMi (the thesis' tracking controller).

    Grasp-centre command ``gain x (target - current)`` in action units (an action of 1 moves the grasp
    centre ``pos_scale`` m), gap command = the decoded distance between the two gripper centres, mapped
    from ``gap_range`` to [-1, 1].

    The env integrates the command into a grasp-centre target that leads the measured grasp centre, so a
    gain of 1 overshoots: 0.5 was best in zero-shot Fetch -> YuMi Pick & Place on tuning seeds
    8 000 000-8 000 059 (0.67 success at the last step vs 0.17 at 1.5, 0.55 at 0.3).

    A P-controller on a moving target lags it by about ``step / gain``; ``feedforward`` adds that many
    times the target's own change since the previous step (``target_grasp_centre_step``, written by
    :class:`~tbc.pipeline.Translator`) to the command, so the grasp centre moves *with* the target
    instead of behind it (a pusher that lags its teacher's path comes down on the object, or arrives late
    and pushes it askew). 0 (default) is the thesis' controller.

    A decoded state gives where the grippers are, not how hard they press: with a box squeezed between
    them, the decoded gap is the box's width, and commanding exactly that gap holds the box without force,
    so it slips out on the way (most Fetch -> YuMi Pick & Place failures, ``docs/lab.md``).
    ``squeeze_below`` turns every decoded gap below it into the ``squeeze_gap`` command (the closing
    command of YuMi's own scripted grasp), so a decoded grasp becomes a firm one. It suits tasks that carry
    the object; on Push (grippers closed beside the object) it costs success, so it is off by default.

    Args:
        gain: Proportional gain on the grasp-centre error (metres -> action units x ``pos_scale``).
        pos_scale: Metres per unit of position action of the env.
        gap_range: Gap (m) at action -1 and +1.
        squeeze_below: Decoded gaps (m) below this are commanded as ``squeeze_gap``; ``None``: off.
        squeeze_gap: Gap (m) commanded for a decoded grasp (the lower end of ``gap_range`` by default).
        feedforward: Weight of the target's last step in the command (velocity feed-forward); 0: off.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tbc.controllers.tracking import YumiConstrainedTracker
        >>> tr = YumiConstrainedTracker(gain=1.0)
        >>> td = TensorDict({"observation": torch.zeros(1, 33), "target_grasp_centre": torch.tensor([[0.01, 0, 0]]),
        ...                  "target_left": torch.tensor([[0.0, 0.0625, 0]]), "target_right": torch.tensor([[0.0, -0.0625, 0]])}, [1])
        >>> [round(float(a), 3) for a in tr(td)["action"][0]]
        [0.0, 0.2, 0.0, 0.0]
        >>> td["target_grasp_centre_step"] = torch.tensor([[0.0, 0.01, 0.0]])
        >>> [round(float(a), 3) for a in YumiConstrainedTracker(gain=1.0, feedforward=1.0)(td)["action"][0]]
        [0.0, 0.2, 0.2, 0.0]
    """

    in_keys = ["observation", "target_grasp_centre", "target_left", "target_right"]
    out_keys = ["action"]
    position_key = "target_grasp_centre"

    def __init__(self, gain: float = 0.5, pos_scale: float = 0.05, gap_range: tuple[float, float] = (0.05, 0.20),
                 squeeze_below: float | None = None, squeeze_gap: float | None = None,
                 feedforward: float = 0.0) -> None:
        super().__init__(gain, feedforward)
        self.pos_scale = float(pos_scale)
        self.gap_lo, self.gap_hi = map(float, gap_range)
        if not self.gap_lo < self.gap_hi:
            raise ValueError(f"gap_range must be (low, high) with low < high, got {gap_range!r}")
        if squeeze_below is not None and (isinstance(squeeze_below, bool) or not squeeze_below > 0):
            raise ValueError(f"squeeze_below must be a gap > 0 in metres or None, got {squeeze_below!r}")
        self.squeeze_below = None if squeeze_below is None else float(squeeze_below)
        self.squeeze_gap = self.gap_lo if squeeze_gap is None else float(squeeze_gap)
        if not self.gap_lo <= self.squeeze_gap <= self.gap_hi:
            raise ValueError(f"squeeze_gap must lie in gap_range {gap_range!r}, got {squeeze_gap!r}")

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        current = td.get("observation")[..., 0:3]
        move = self.gain * (td.get("target_grasp_centre") - current) / self.pos_scale + self._feedforward(td, self.pos_scale)
        gap = (td.get("target_left") - td.get("target_right")).norm(dim=-1, keepdim=True)
        if self.squeeze_below is not None:
            gap = torch.where(gap < self.squeeze_below, torch.full_like(gap, self.squeeze_gap), gap)
        a0 = 2.0 * (gap - self.gap_lo) / (self.gap_hi - self.gap_lo) - 1.0
        td.set("action", torch.cat([a0, move], dim=-1).clamp(-1.0, 1.0))
        return td


class FetchTracker(_Tracker):
    """Cartesian P-controller of Fetch: gripper towards the decoded gripper position, fingers to the decoded opening.

    Args:
        gain: Proportional gain on the gripper error (metres -> action units x ``pos_scale``).
        pos_scale: Metres per unit of position action.
        feedforward: Weight of the target's last step (``target_grip_step``) in the command, as in
            :class:`YumiConstrainedTracker`; 0: off.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tbc.controllers.tracking import FetchTracker
        >>> td = TensorDict({"observation": torch.zeros(1, 25), "target_grip": torch.tensor([[0.0, 0.02, 0.0]]),
        ...                  "target_fingers": torch.full((1, 2), 0.05)}, [1])
        >>> [round(float(a), 3) for a in FetchTracker()(td)["action"][0]]
        [0.0, 0.4, 0.0, 1.0]
    """

    in_keys = ["observation", "target_grip", "target_fingers"]
    out_keys = ["action"]
    position_key = "target_grip"

    def __init__(self, gain: float = 1.0, pos_scale: float = 0.05, feedforward: float = 0.0) -> None:
        super().__init__(gain, feedforward)
        self.pos_scale = float(pos_scale)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        obs = td.get("observation")
        move = self.gain * (td.get("target_grip") - obs[..., 0:3]) / self.pos_scale + self._feedforward(td, self.pos_scale)
        fingers = 20.0 * (td.get("target_fingers") - obs[..., 9:11]).mean(dim=-1, keepdim=True)
        td.set("action", torch.cat([move, fingers], dim=-1).clamp(-1.0, 1.0))
        return td
