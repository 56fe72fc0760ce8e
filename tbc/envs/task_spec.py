"""`TaskSpec`: one episode's task, expressed in the table frame so any robot's scene can replay it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["TaskSpec", "Workspace"]


def _vec(name: str, value: Any, size: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as err:
        raise TypeError(f"TaskSpec.{name} must be a sequence of {size} floats, got {value!r}") from err
    if arr.shape != (size,):
        raise ValueError(f"TaskSpec.{name} must have {size} elements, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"TaskSpec.{name} must be finite, got {arr.tolist()}")
    return arr


@dataclass(frozen=True)
class TaskSpec:
    """The task of one episode in the **table frame** (origin at the table-top centre, robot facing +x).

    Reusing the spec of one robot's episode on another robot's env gives a *twin* episode: the object
    starts at the same place on the table and has to reach the same goal.

    Args:
        object_pos: Object start position (x, y, z) in the table frame, metres (z is the object centre).
        goal: Goal position of the object (x, y, z) in the table frame.
        object_quat: Object start orientation (w, x, y, z).
        extra: Variant state, e.g. ``{"platform_angle": -0.75}`` for the rotating platform.

    Example:
        >>> from tbc.envs import TaskSpec
        >>> spec = TaskSpec(object_pos=(0.05, -0.1, 0.025), goal=(0.0, 0.1, 0.2))
        >>> spec.goal.tolist()
        [0.0, 0.1, 0.2]
        >>> TaskSpec.from_dict(spec.to_dict()) == spec
        True
    """

    object_pos: np.ndarray
    goal: np.ndarray
    object_quat: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    extra: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "object_pos", _vec("object_pos", self.object_pos, 3))
        object.__setattr__(self, "goal", _vec("goal", self.goal, 3))
        quat = _vec("object_quat", self.object_quat, 4)
        norm = np.linalg.norm(quat)
        if norm < 1e-9:
            raise ValueError(f"TaskSpec.object_quat must be a non-zero quaternion, got {quat.tolist()}")
        object.__setattr__(self, "object_quat", quat / norm)
        if not isinstance(self.extra, dict):
            raise TypeError(f"TaskSpec.extra must be a dict, got {type(self.extra).__name__}")
        object.__setattr__(self, "extra", {str(k): float(v) for k, v in self.extra.items()})

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TaskSpec):
            return NotImplemented
        return (
            np.array_equal(self.object_pos, other.object_pos)
            and np.array_equal(self.goal, other.goal)
            and np.array_equal(self.object_quat, other.object_quat)
            and self.extra == other.extra
        )

    __hash__ = None  # type: ignore[assignment]

    def to_dict(self) -> dict[str, Any]:
        """Plain-python form (JSON-serialisable)."""
        return {
            "object_pos": self.object_pos.tolist(),
            "goal": self.goal.tolist(),
            "object_quat": self.object_quat.tolist(),
            "extra": dict(self.extra),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TaskSpec:
        """Inverse of :meth:`to_dict`."""
        unknown = set(data) - {"object_pos", "goal", "object_quat", "extra"}
        if unknown:
            raise ValueError(f"unknown TaskSpec fields {sorted(unknown)}")
        return cls(**data)


@dataclass(frozen=True)
class Workspace:
    """Where a robot samples and accepts tasks, in the table frame.

    Args:
        center: Centre of the sampling region (x, y) - usually the gripper's rest position.
        object_range: Half-width of the object start square around ``center``.
        min_object_distance: Minimum xy distance between the object start and ``center``.
        goal_range: Half-widths (x, y) of the goal square around ``center``.
        goal_height: Range of goal heights above the object's resting height for lifted goals.
        reach_low: Lower corner (x, y, z) of the box of reachable object/goal positions.
        reach_high: Upper corner of that box.
        parking: Where an object waits out of reach (button task), table frame.

    Example:
        >>> from tbc.envs import Workspace
        >>> ws = Workspace(center=(0.0, 0.0), object_range=0.12, min_object_distance=0.0,
        ...                goal_range=(0.12, 0.12), goal_height=(0.0, 0.2),
        ...                reach_low=(-0.2, -0.3, 0.0), reach_high=(0.2, 0.3, 0.4), parking=(0.3, 0.45, 0.03))
        >>> ws.contains([0.0, 0.0, 0.1])
        True
    """

    center: tuple[float, float]
    object_range: float
    min_object_distance: float
    goal_range: tuple[float, float]
    goal_height: tuple[float, float]
    reach_low: tuple[float, float, float]
    reach_high: tuple[float, float, float]
    parking: tuple[float, float, float]

    def contains(self, point: Any, tol: float = 1e-9) -> bool:
        """Whether a table-frame point lies inside the reach box."""
        p = np.asarray(point, dtype=np.float64)
        return bool(np.all(p >= np.asarray(self.reach_low) - tol) and np.all(p <= np.asarray(self.reach_high) + tol))
