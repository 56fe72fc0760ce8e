"""Prioritised episode replay in pure torch: which episodes a HER buffer draws, and how often.

TorchRL's :class:`~torchrl.data.PrioritizedSampler` needs TorchRL's C++ segment trees, which fail to
load against this stack's torch build (``torchrl._torchrl``: undefined symbol, torch 2.13 with torchrl
0.15), so :class:`ProportionalSampler` implements the same ``Sampler`` interface with a cumulative sum
over the priorities, rebuilt only after a write (a HER trainer writes once per cycle and samples
``updates_per_cycle`` times in between) and a binary search per draw.

:class:`GoalMotionPriority` scores whole episodes by how far their achieved goal travelled;
:func:`tbc.replay.make_her_buffer` wires the two together with ``priority="goal_motion"``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.data.replay_buffers.samplers import Sampler

__all__ = ["GoalMotionPriority", "ProportionalSampler"]


class ProportionalSampler(Sampler):
    """Draw storage rows with replacement, each in proportion to its priority (no importance weights).

    New rows get priority 1 until :meth:`update_priority` sets theirs. Draws use the buffer's
    generator when it has one, else torch's global RNG (saved by the trainer's checkpoints, so a resumed
    run draws the same rows).

    Args:
        capacity: Rows of the storage it serves.

    Raises:
        ValueError: If ``capacity`` is not a positive int.

    Example:
        >>> import torch
        >>> from torchrl.data import LazyTensorStorage, ReplayBuffer
        >>> from tbc.replay_priority import ProportionalSampler
        >>> rb = ReplayBuffer(storage=LazyTensorStorage(10), sampler=ProportionalSampler(10), batch_size=1000)
        >>> index = rb.extend(torch.arange(4))
        >>> rb.update_priority(index, torch.tensor([0.0, 0.0, 1.0, 3.0]))
        >>> sorted(set(rb.sample().tolist()))
        [2, 3]
    """

    requires_shared_state = True

    def __init__(self, capacity: int) -> None:
        if isinstance(capacity, bool) or not isinstance(capacity, int) or capacity < 1:
            raise ValueError(f"capacity must be a positive int, got {capacity!r}")
        self.capacity = capacity
        self._priority = torch.zeros(capacity, dtype=torch.float64)
        self._cdf: torch.Tensor | None = None

    def extend(self, index: torch.Tensor) -> None:
        index = torch.as_tensor(index, dtype=torch.long).reshape(-1)
        self._priority[index] = 1.0
        self._cdf = None

    def add(self, index: int) -> None:
        self.extend(torch.as_tensor([index]))

    def update_priority(self, index: int | torch.Tensor, priority: float | torch.Tensor, *,
                        storage: Any = None) -> None:
        index = torch.as_tensor(index, dtype=torch.long).reshape(-1)
        priority = torch.as_tensor(priority, dtype=torch.float64).detach().cpu().reshape(-1)
        if priority.numel() == 1:
            priority = priority.expand(index.numel())
        if priority.numel() != index.numel():
            raise ValueError(f"got {priority.numel()} priorities for {index.numel()} rows")
        if not bool(torch.isfinite(priority).all()) or bool((priority < 0).any()):
            raise ValueError("priorities must be finite and >= 0")
        self._priority[index] = priority
        self._cdf = None

    def sample(self, storage: Any, batch_size: int) -> tuple[torch.Tensor, dict]:
        n = len(storage)
        if n == 0:
            raise RuntimeError("cannot sample from an empty storage")
        if self._cdf is None or self._cdf.numel() != n:
            self._cdf = torch.cumsum(self._priority[:n], 0)
        total = float(self._cdf[-1])
        if not total > 0:
            raise RuntimeError("every stored row has priority 0: nothing can be drawn")
        mass = torch.rand(batch_size, dtype=torch.float64, generator=self._rng) * total
        index = torch.searchsorted(self._cdf, mass, right=True).clamp_(max=n - 1)
        return index, {}

    def state_dict(self) -> dict[str, Any]:
        """The priorities up to the last non-zero one (the rest are 0: unwritten rows) and the capacity."""
        nonzero = torch.nonzero(self._priority).reshape(-1)
        n = int(nonzero[-1]) + 1 if nonzero.numel() else 0
        return {"priority": self._priority[:n].clone(), "capacity": self.capacity}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """Load a :meth:`state_dict` (or one holding all ``capacity`` priorities, without ``"capacity"``).

        Raises:
            ValueError: The state is of a sampler with another capacity.
        """
        priority = torch.as_tensor(state_dict["priority"], dtype=torch.float64).reshape(-1)
        capacity = int(state_dict.get("capacity", priority.numel()))
        if capacity != self.capacity or priority.numel() > capacity:
            raise ValueError(f"saved priorities have shape ({capacity},), this sampler ({self.capacity},)")
        self._priority = torch.zeros(self.capacity, dtype=torch.float64)
        self._priority[: priority.numel()] = priority
        self._cdf = None

    def _empty(self) -> None:
        self._priority.zero_()
        self._cdf = None

    def dumps(self, path: str | Path) -> None:
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        torch.save(self.state_dict(), path / "sampler_priority.pt")

    def loads(self, path: str | Path) -> None:
        self.load_state_dict(torch.load(Path(path) / "sampler_priority.pt", weights_only=True))

    def __repr__(self) -> str:
        return f"ProportionalSampler(capacity={self.capacity})"


class GoalMotionPriority:
    """Episode priority from how far the achieved goal travelled: ``floor + min(path length, clip)``.

    Every transition of an episode gets its episode's priority, so with a proportional sampler an
    episode is drawn in proportion to it and its steps uniformly, the idea of energy-based hindsight
    prioritisation (Zhao & Tresp, 2018) with the goal's path length in place of the object's energy.
    Where the object is rarely touched (Fetch Push early on, ~10 % of episodes), the episodes that
    moved it are the only ones that teach the critic that actions matter; this samples them more often.
    An episode that never moved the goal keeps ``floor`` (> 0), so it is still drawn.

    Args:
        clip: Path length [goal units, m] beyond which an episode is not favoured more. Defaults to 0.1.
        floor: Priority of an episode whose goal never moved; ``None`` for ``clip / 10``.
        axis_weights: Scale of each goal component in the path length (``None``: all 1). With an object
            position as the goal, ``(1, 1, 3)`` counts a lift three times a slide of the same length, the
            height term of Zhao & Tresp's energy: where lifting is the rare skill (Pick & Place), the
            episodes that lifted the object stand out from those that only pushed it.
        achieved_goal_key: Goal reached by each transition. Defaults to ``("next", "achieved_goal")``.
        prev_achieved_goal_key: Goal before it. Defaults to ``"achieved_goal"``.
        done_key: Episode-end flag. Defaults to ``("next", "done")``.

    Raises:
        ValueError: If ``clip`` or ``floor`` is not positive, or ``axis_weights`` holds a negative or
            non-finite number or only zeros (at call time: if its length is not the goal's).

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tbc.replay import GoalMotionPriority
        >>> ag = torch.tensor([[0.0], [0.0], [0.0], [0.0], [0.2], [0.3]])  # two 3-step episodes
        >>> data = TensorDict({"achieved_goal": ag[[0, 1, 2, 3, 4, 5]],
        ...     "next": {"achieved_goal": ag[[1, 2, 2, 4, 5, 5]],
        ...              "done": torch.tensor([[False], [False], [True], [False], [False], [True]])}}, [6])
        >>> GoalMotionPriority(clip=0.1)(data)
        tensor([0.0100, 0.0100, 0.0100, 0.1100, 0.1100, 0.1100])
    """

    def __init__(self, clip: float = 0.1, floor: float | None = None, *,
                 achieved_goal_key: NestedKey = ("next", "achieved_goal"),
                 prev_achieved_goal_key: NestedKey = "achieved_goal",
                 done_key: NestedKey = ("next", "done"),
                 axis_weights: tuple[float, ...] | list[float] | None = None) -> None:
        if isinstance(clip, bool) or not isinstance(clip, (int, float)) or not clip > 0:
            raise ValueError(f"clip must be a positive number, got {clip!r}")
        floor = clip / 10 if floor is None else floor
        if isinstance(floor, bool) or not isinstance(floor, (int, float)) or not floor > 0:
            raise ValueError(f"floor must be a positive number or None, got {floor!r}")
        self.clip, self.floor = float(clip), float(floor)
        self.axis_weights = None if axis_weights is None else _check_axis_weights(axis_weights)
        self.achieved_goal_key, self.prev_achieved_goal_key = achieved_goal_key, prev_achieved_goal_key
        self.done_key = done_key

    def __call__(self, data: TensorDictBase) -> torch.Tensor:
        """Priorities ``[N]`` of the rows of ``data`` (``[N]``, whole episodes one after another)."""
        if data.batch_dims != 1:
            raise ValueError(f"data must be 1-D (episodes one after another), got batch_size {tuple(data.batch_size)}")
        for key in (self.achieved_goal_key, self.prev_achieved_goal_key, self.done_key):
            if data.get(key, None) is None:
                raise ValueError(f"data has no {key!r} entry, needed for the goal-motion priority")
        delta = data.get(self.achieved_goal_key).float() - data.get(self.prev_achieved_goal_key).float()
        if self.axis_weights is not None:
            if delta.shape[-1] != len(self.axis_weights):
                raise ValueError(f"axis_weights has {len(self.axis_weights)} entries, the goal "
                                 f"{delta.shape[-1]} components")
            delta = delta * torch.tensor(self.axis_weights, dtype=delta.dtype, device=delta.device)
        step = torch.linalg.vector_norm(delta, dim=-1)
        done = data.get(self.done_key).reshape(data.shape[0], -1)[:, 0].long()
        episode = torch.cumsum(done, 0) - done  # episode number of each row
        length = torch.zeros(int(episode[-1]) + 1 if len(episode) else 0, dtype=step.dtype, device=step.device)
        length.index_add_(0, episode, step)
        return self.floor + length.clamp(max=self.clip)[episode]

    def __repr__(self) -> str:
        weights = "" if self.axis_weights is None else f", axis_weights={self.axis_weights}"
        return f"GoalMotionPriority(clip={self.clip}, floor={self.floor}{weights})"


def _check_axis_weights(weights: Any) -> tuple[float, ...]:
    """``weights`` as a tuple of floats, or a ``ValueError``/``TypeError`` saying what is wrong."""
    import math

    if isinstance(weights, (str, bytes)) or not hasattr(weights, "__iter__"):
        raise TypeError(f"axis_weights must be a sequence of numbers, got {weights!r}")
    out = tuple(weights)
    if not out or any(isinstance(w, bool) or not isinstance(w, (int, float)) for w in out):
        raise TypeError(f"axis_weights must be a non-empty sequence of numbers, got {weights!r}")
    if any(not math.isfinite(w) or w < 0 for w in out) or not any(w > 0 for w in out):
        raise ValueError(f"axis_weights must be finite numbers >= 0, not all 0, got {weights!r}")
    return tuple(float(w) for w in out)
