"""HER replay: torchrl's :class:`~torchrl.data.HERReplayBuffer` set up for goal-conditioned DDPG.

What this module settles (each measured on torchrl 0.15, see ``tests/test_replay.py``):

* **Which achieved goal.** A transition ``t`` stores ``achieved_goal`` (reached *before* action
  ``t``) and ``("next", "achieved_goal")`` (reached *by* it); its reward is
  ``R(next achieved goal, desired goal)``. :func:`make_her_buffer` relabels from
  ``achieved_goal_key=("next", "achieved_goal")``. With ``"future"``, the goal of transition ``t``
  is then drawn uniformly from ``ag_{t+1}, ..., ag_T`` of the same episode: **the current
  transition may be picked**, and then the goal is the state its own action reached (reward 0).
  This is exactly HER baselines (``future_t`` in ``[t + 1, T]`` over the ``T + 1`` achieved goals).
  TorchRL's default ``achieved_goal_key="achieved_goal"`` is off by one (it can relabel with the
  goal already achieved before acting and never uses ``ag_T``).
* **Episodes never interleave.** HERReplayBuffer finds episodes from ``("next", "done")`` in a 1-D
  storage, so each episode must be stored contiguously. A collector batch of ``n`` envs written with
  ``rb.extend(batch.reshape(-1))`` puts pieces of different episodes next to each other, and HER
  then relabels with goals of other envs' episodes. :class:`EpisodeWriter` keeps each env's
  unfinished episode aside and writes only whole episodes (``flush()`` writes the rest).
  ``Collector(..., set_truncated=True)`` also gives correct boundaries, but it cuts every episode at
  every batch end, so "future"/"final" only see the piece inside one batch.
* **Wrap-around.** When the storage is full, an episode may run across the end of the storage;
  :class:`EpisodeHERReplayBuffer` treats the storage as circular (the write cursor stays an episode
  boundary), so those episodes keep their whole future instead of being cut at index ``N - 1``.
* **Transforms.** A replay-buffer transform runs *before* relabelling; do not concatenate
  observation and goal in one (the networks in :mod:`tbc.modules` concatenate internally).
"""

from __future__ import annotations

import copy
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey, unravel_key
from torchrl.data import HERReplayBuffer, LazyMemmapStorage, LazyTensorStorage
from torchrl.data.replay_buffers.her import HindsightStrategy

from tbc.replay_priority import GoalMotionPriority, ProportionalSampler
from tbc.replay_writer import EpisodeWriter

__all__ = [
    "sparse_goal_reward",
    "from_compute_reward",
    "GoalRewardFn",
    "EpisodeHERReplayBuffer",
    "GoalMotionPriority",
    "ProportionalSampler",
    "make_her_buffer",
    "EpisodeWriter",
    "sample_with_demos",
]

GoalRewardCallable = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]

# the key of EpisodeHERReplayBuffer.state_dict that marks a storage cut to its written rows
_COMPACT_CAPACITY = "tbc_compact_capacity"


def sparse_goal_reward(
    achieved: torch.Tensor, desired: torch.Tensor, threshold: float = 0.05
) -> torch.Tensor:
    """Sparse goal reward: 0 where ``||achieved - desired|| < threshold``, else -1.

    The torch twin of the envs' ``compute_reward(achieved_goal, desired_goal, info)``; batched over
    leading dims (the norm is over the last one).

    Args:
        achieved: Achieved goals ``[..., goal_dim]``.
        desired: Desired goals ``[..., goal_dim]`` (broadcastable).
        threshold: Success distance. Defaults to 0.05 (m).

    Returns:
        Float tensor of shape ``[...]`` with values in ``{-1, 0}``.

    Example:
        >>> import torch
        >>> from tbc.replay import sparse_goal_reward
        >>> sparse_goal_reward(torch.tensor([[0.0, 0.0], [1.0, 0.0]]), torch.tensor([0.04, 0.0]))
        tensor([ 0., -1.])
    """
    dist = torch.linalg.vector_norm(achieved - desired, dim=-1)
    dtype = achieved.dtype if achieved.is_floating_point() else torch.float32
    return (dist < threshold).to(dtype) - 1.0


def from_compute_reward(compute_reward: Callable[..., Any]) -> GoalRewardCallable:
    """Wrap an env's numpy ``compute_reward(achieved, desired, info)`` as a torch goal reward.

    Args:
        compute_reward: e.g. ``env.unwrapped.compute_reward`` of a gymnasium-robotics env (batched
            over leading dims).

    Returns:
        A function ``(achieved, desired) -> reward`` on torch tensors (float32, shape ``[...]``).

    Example:
        >>> import numpy as np, torch
        >>> from tbc.replay import from_compute_reward
        >>> def compute_reward(a, d, info):
        ...     return -(np.linalg.norm(a - d, axis=-1) >= 0.05).astype(np.float64)
        >>> from_compute_reward(compute_reward)(torch.zeros(2, 3), torch.tensor([[0.0, 0, 0], [1, 0, 0]]))
        tensor([ 0., -1.])
    """

    def reward(achieved: torch.Tensor, desired: torch.Tensor) -> torch.Tensor:
        out = compute_reward(achieved.detach().cpu().numpy(), desired.detach().cpu().numpy(), None)
        # "+ 0.0" turns a -0.0 from a negated boolean into 0.0
        return torch.as_tensor(np.asarray(out) + 0.0, dtype=torch.float32, device=achieved.device)

    return reward


class GoalRewardFn:
    """Adapt a goal reward ``(achieved, desired) -> reward`` to HERReplayBuffer's ``reward_fn(td)``.

    Reads ``achieved_goal_key`` and ``goal_key`` from the relabelled transition and returns the
    reward with shape ``[*batch, 1]``.

    Args:
        reward_fn: Goal reward, e.g. :func:`sparse_goal_reward`. Defaults to it.
        achieved_goal_key: Key of the goal reached by the transition. Defaults to
            ``("next", "achieved_goal")``.
        goal_key: Desired-goal key. Defaults to ``"desired_goal"``.
        **kwargs: Extra keyword arguments of ``reward_fn`` (e.g. ``threshold=0.05``).

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tbc.replay import GoalRewardFn
        >>> td = TensorDict({"desired_goal": torch.zeros(2, 3),
        ...                  "next": {"achieved_goal": torch.tensor([[0.0, 0, 0], [1, 0, 0]])}}, [2])
        >>> GoalRewardFn(threshold=0.05)(td)
        tensor([[ 0.],
                [-1.]])
    """

    def __init__(
        self,
        reward_fn: GoalRewardCallable = sparse_goal_reward,
        *,
        achieved_goal_key: NestedKey = ("next", "achieved_goal"),
        goal_key: NestedKey = "desired_goal",
        **kwargs: Any,
    ) -> None:
        if not callable(reward_fn):
            raise TypeError(f"reward_fn must be callable, got {type(reward_fn).__name__}")
        self.reward_fn = reward_fn
        self.achieved_goal_key = achieved_goal_key
        self.goal_key = goal_key
        self.kwargs = kwargs

    def __call__(self, tensordict: TensorDictBase) -> torch.Tensor:
        reward = self.reward_fn(tensordict.get(self.achieved_goal_key), tensordict.get(self.goal_key), **self.kwargs)
        return torch.as_tensor(reward).reshape(*tensordict.batch_size, 1)


def _resize_rows(rows: dict[str, torch.Tensor], n: int) -> OrderedDict:
    """A TensorDict state dict (flat keys, batch sizes in ``_metadata``) with ``n`` rows: cut or zero-padded.

    The tensors are new ones (saving a view would write the whole tensor it views).
    """
    out: OrderedDict = OrderedDict()
    for key, value in rows.items():
        new = value.new_zeros((n, *value.shape[1:]))
        k = min(n, len(value))
        new[:k] = value[:k]
        out[key] = new
    metadata = copy.deepcopy(getattr(rows, "_metadata", None))
    if metadata is not None:
        for entry in metadata.values():
            size = entry.get("batch_size") if isinstance(entry, dict) else None
            if size is not None and len(size) > 0:
                entry["batch_size"] = torch.Size([n, *size[1:]])
        out._metadata = metadata  # type: ignore[attr-defined]
    return out


class EpisodeHERReplayBuffer(HERReplayBuffer):
    """:class:`~torchrl.data.HERReplayBuffer` whose episodes may wrap around a full storage.

    Same constructor and behaviour as the parent; only the episode lookup differs once the storage is
    full: an episode that runs from the end of the storage to its start is one episode (the write
    cursor remains a boundary, as in the parent). Before the storage is full the two are identical.

    With ``n_steps > 1`` every sampled transition ``t`` becomes an n-step one *after* relabelling:
    ``("next", reward)`` is ``sum_k gamma^k R(ag_{t+k+1}, g)`` over ``k < m`` with the row's (possibly
    relabelled) goal ``g``, the other ``"next"`` entries come from transition ``t + m - 1``, and
    ``steps_to_next_obs`` holds ``m = min(n_steps, steps left in the episode)``, which TorchRL's value
    estimators read to discount the bootstrap by ``gamma ** m``. Relabelling happens at sample time,
    so TorchRL's write-time :class:`~torchrl.envs.transforms.MultiStepTransform` cannot do this. The
    returns are those of the behaviour policy (no off-policy correction), the usual bias of n-step
    HER.

    Args:
        reward_fn: Goal reward reading a relabelled TensorDict (see :class:`GoalRewardFn`).
        n_steps: Length of the sampled returns; 1 (default) is plain one-step HER.
        gamma: Discount of the n-step returns; required when ``n_steps > 1``.
        steps_key: Where the number of steps to the next observation goes.
        priority_fn: Maps the rows written by each :meth:`extend` (whole episodes) to their priorities,
            e.g. :class:`~tbc.replay_priority.GoalMotionPriority`; needs a
            :class:`~tbc.replay_priority.ProportionalSampler` as ``sampler``. ``None`` (default): the
            sampler's own priorities, if any.
        **kwargs: Those of :class:`~torchrl.data.HERReplayBuffer`.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import LazyTensorStorage
        >>> from tbc.replay import EpisodeHERReplayBuffer, GoalRewardFn
        >>> rb = EpisodeHERReplayBuffer(GoalRewardFn(), storage=LazyTensorStorage(100), batch_size=4,
        ...                             achieved_goal_key=("next", "achieved_goal"))
        >>> ep = TensorDict({"desired_goal": torch.ones(5, 2), "achieved_goal": torch.zeros(5, 2),
        ...     "next": {"achieved_goal": torch.zeros(5, 2), "reward": -torch.ones(5, 1),
        ...              "done": torch.arange(5).unsqueeze(-1) == 4}}, [5])
        >>> _ = rb.extend(ep)
        >>> rb.sample()[("next", "reward")].shape
        torch.Size([4, 1])
    """

    def __init__(self, reward_fn: Callable[[TensorDictBase], torch.Tensor], *, n_steps: int = 1,
                 gamma: float | None = None, steps_key: NestedKey = "steps_to_next_obs",
                 priority_fn: Callable[[TensorDictBase], torch.Tensor] | None = None, **kwargs: Any) -> None:
        if isinstance(n_steps, bool) or not isinstance(n_steps, int) or n_steps < 1:
            raise ValueError(f"n_steps must be a positive int, got {n_steps!r}")
        if n_steps > 1 and (gamma is None or isinstance(gamma, bool) or not 0 < float(gamma) <= 1):
            raise ValueError(f"n_steps > 1 needs the discount gamma in (0, 1], got {gamma!r}")
        if priority_fn is not None:
            if not callable(priority_fn):
                raise TypeError(f"priority_fn must be callable, got {type(priority_fn).__name__}")
            if not isinstance(kwargs.get("sampler"), ProportionalSampler):
                raise ValueError(f"priority_fn needs sampler=ProportionalSampler(...), got {kwargs.get('sampler')!r}")
        super().__init__(reward_fn, **kwargs)
        self.n_steps, self.gamma, self.steps_key = n_steps, None if gamma is None else float(gamma), steps_key
        self.priority_fn = priority_fn

    def extend(self, tensordicts: TensorDictBase, *, update_priority: bool | None = None) -> torch.Tensor:
        """Write whole episodes; with a ``priority_fn`` their rows get its priorities."""
        if self.priority_fn is None:
            return super().extend(tensordicts, update_priority=update_priority)
        priority = self.priority_fn(tensordicts)
        index = super().extend(tensordicts, update_priority=False)
        self.update_priority(index, priority)
        return index

    def _sample(self, batch_size: int) -> tuple[Any, dict]:
        data, info = super()._sample(batch_size)  # HER-relabelled one-step transitions
        if self.n_steps == 1:
            return data, info
        episode_ends = self._get_episode_ends(self._storage)
        idx = info["index"][0] if isinstance(info["index"], tuple) else info["index"]
        idx = torch.as_tensor(idx).to(torch.long)
        steps = torch.ones(idx.shape[0], 1, dtype=torch.long, device=data.device)
        if len(episode_ends) == 0:  # no finished episode yet: no boundary is known, stay one-step
            with data.unlock_():
                data.set(self.steps_key, steps)
            return data, info
        _, ep_end = self._get_episode_range(idx, episode_ends)
        n = len(self._storage)
        offsets = torch.arange(self.n_steps, device=idx.device)
        rows = idx.unsqueeze(-1) + offsets  # [B, n]: t, t + 1, ... (unwrapped, like ep_end)
        valid = rows <= ep_end.to(idx.device).unsqueeze(-1)
        rows = torch.minimum(rows, ep_end.to(idx.device).unsqueeze(-1)) % n
        future = self._storage.get(rows.reshape(-1)).reshape(*rows.shape).to(data.device)
        goal = data.get(self.goal_key)
        relabel = future.select(self.achieved_goal_key).clone()
        relabel.set(self.goal_key, goal.unsqueeze(1).expand(*rows.shape, goal.shape[-1]))
        rewards = self.reward_fn(relabel).reshape(*rows.shape).to(data.get(self.reward_key).dtype)
        valid = valid.to(data.device)
        discounts = self.gamma ** offsets.to(device=data.device, dtype=rewards.dtype)
        ret = (rewards * discounts * valid).sum(-1, keepdim=True)
        m = valid.sum(-1)  # steps taken, >= 1
        last = future[torch.arange(rows.shape[0], device=data.device), m - 1]
        with data.unlock_():
            data.set(self.reward_key, ret.reshape(data.get(self.reward_key).shape))
            nxt = last.get("next")
            for key in nxt.keys(True, True):
                full = ("next", *((key,) if isinstance(key, str) else key))
                if full != unravel_key(self.reward_key) and full != unravel_key(self._next_key(self.goal_key)) \
                        and data.get(full, None) is not None:
                    data.set(full, nxt.get(key))
            data.set(self.steps_key, m.unsqueeze(-1))
        return data, info

    def state_dict(self) -> dict[str, Any]:
        """The parent's state, with a storage that is not full cut to its written rows.

        TorchRL's tensor storages save their whole capacity: a run that has written 300 of a million rows
        would write 280 MB per checkpoint. Rows ``[0, len)`` are the written ones until the storage is
        full (the writer fills it from index 0), so only those are kept, with the capacity beside them;
        :meth:`load_state_dict` pads them back. A full storage is saved as the parent saves it.
        """
        state = super().state_dict()
        saved = state.get("_storage")
        rows = saved.get("_storage") if isinstance(saved, dict) else None
        capacity, n = getattr(self._storage, "max_size", None), len(self._storage)
        if (isinstance(rows, dict) and rows and isinstance(capacity, int) and n < capacity
                and all(isinstance(v, torch.Tensor) and v.shape[:1] == (capacity,) for v in rows.values())):
            state["_storage"] = {**saved, "_storage": _resize_rows(rows, n), _COMPACT_CAPACITY: capacity}
        return state

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """Load a state of :meth:`state_dict` (a cut storage is padded back to its capacity) or the parent's.

        Raises:
            ValueError: The saved storage was cut from a storage of another capacity than this one.
        """
        saved = state_dict.get("_storage")
        if isinstance(saved, dict) and _COMPACT_CAPACITY in saved:
            capacity = saved[_COMPACT_CAPACITY]
            if capacity != getattr(self._storage, "max_size", None):
                raise ValueError(f"the saved replay storage has capacity {capacity}, this buffer's "
                                 f"{getattr(self._storage, 'max_size', None)}")
            rows = _resize_rows(saved["_storage"], capacity)
            saved = {k: v for k, v in saved.items() if k != _COMPACT_CAPACITY}
            state_dict = {**state_dict, "_storage": {**saved, "_storage": rows}}
        super().load_state_dict(state_dict)

    def _storage_cache_key(self, storage: Any) -> tuple:
        # torchrl 0.15 keys its episode-end cache on the storage's raw ``_last_cursor``, a tensor after
        # ``extend``: once the storage is full two keys are compared element-wise and ``sample`` raises.
        # The writer's count of written rows changes with every write and is a plain int.
        count = getattr(self._writer, "_write_count", None)
        count = int(count) if count is not None else int(torch.as_tensor(storage._last_cursor).max())
        return (len(storage), count, bool(getattr(storage, "_is_full", False)))

    def _get_episode_range(
        self, idx: torch.Tensor, episode_ends: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        n = len(self._storage)
        idx = idx.to(episode_ends.device)
        n_ends = len(episode_ends)
        pos = torch.searchsorted(episode_ends, idx, right=False)
        wrapped = pos >= n_ends  # after the last boundary: the episode continues at index 0
        ep_end = torch.where(wrapped, episode_ends[0] + n, episode_ends[pos.clamp(max=n_ends - 1)])
        ep_start = torch.where(
            pos == 0, episode_ends[-1] + 1 - n, episode_ends[(pos - 1).clamp(min=0)] + 1
        )
        return ep_start, ep_end

    def _sample_goal_indices(
        self, her_idx: torch.Tensor, ep_starts: torch.Tensor, ep_ends: torch.Tensor, storage_len: int
    ) -> torch.Tensor:
        goal_idx = super()._sample_goal_indices(her_idx, ep_starts, ep_ends, storage_len)
        return goal_idx % storage_len


def make_her_buffer(
    reward_fn: GoalRewardCallable | GoalRewardFn,
    capacity: int,
    batch_size: int,
    *,
    her_ratio: float = 0.8,
    strategy: Literal["future", "final", "episode", "random"] = "future",
    storage: Literal["lazy", "memmap"] = "lazy",
    scratch_dir: str | Path | None = None,
    goal_key: NestedKey = "desired_goal",
    achieved_goal_key: NestedKey = ("next", "achieved_goal"),
    reward_key: NestedKey = ("next", "reward"),
    end_key: NestedKey = ("next", "done"),
    device: torch.device | str | None = None,
    n_steps: int = 1,
    gamma: float | None = None,
    priority: Literal["uniform", "goal_motion"] = "uniform",
    motion_clip: float = 0.1,
    motion_axis_weights: tuple[float, ...] | None = None,
    motion_floor: float | None = None,
    **kwargs: Any,
) -> EpisodeHERReplayBuffer:
    """Build a HER replay buffer for goal-conditioned DDPG (see the module notes).

    Args:
        reward_fn: Goal reward ``(achieved, desired) -> reward`` such as :func:`sparse_goal_reward`
            (wrapped in a :class:`GoalRewardFn` reading ``achieved_goal_key`` / ``goal_key``), or a
            ready :class:`GoalRewardFn`.
        capacity: Number of transitions kept.
        batch_size: Default sample size.
        her_ratio: Fraction of every sample that is relabelled. Defaults to 0.8.
        strategy: ``"future"`` (default), ``"final"``, ``"episode"`` or ``"random"``.
        storage: ``"lazy"`` (in memory) or ``"memmap"`` (memory-mapped files in ``scratch_dir``).
        scratch_dir: Directory of the memmap files (``storage="memmap"`` only; default: a temp dir).
        goal_key: Desired-goal key. Defaults to ``"desired_goal"``.
        achieved_goal_key: Key the new goals are taken from. Defaults to
            ``("next", "achieved_goal")`` (see the module notes).
        reward_key: Reward key rewritten for relabelled rows. Defaults to ``("next", "reward")``.
        end_key: Episode-end key. Defaults to ``("next", "done")``.
        device: Storage device (``None``: CPU).
        n_steps: Length of the sampled returns (see :class:`EpisodeHERReplayBuffer`). Defaults to 1.
        gamma: Discount of the n-step returns (needed when ``n_steps > 1``).
        priority: ``"uniform"`` (default, HER baselines) or ``"goal_motion"``: episodes drawn in proportion
            to :class:`~tbc.replay_priority.GoalMotionPriority` through a
            :class:`~tbc.replay_priority.ProportionalSampler` (no importance weights: the bias towards
            episodes that moved the object is the point).
        motion_clip: ``clip`` of the goal-motion priority (m). Defaults to 0.1.
        motion_axis_weights: ``axis_weights`` of the goal-motion priority (``None``: all 1).
        motion_floor: ``floor`` of the goal-motion priority (``None``: ``motion_clip / 10``).
        **kwargs: Forwarded to :class:`EpisodeHERReplayBuffer` (``sampler``, ``prefetch``, ...).

    Returns:
        An :class:`EpisodeHERReplayBuffer`. Write collector data through :class:`EpisodeWriter`.

    Raises:
        ValueError: On a bad ``capacity``, ``batch_size``, ``her_ratio``, ``strategy``, ``storage``,
            ``priority``, ``motion_clip``, ``motion_axis_weights`` or ``motion_floor``, either of the last
            two without ``priority="goal_motion"``, or ``scratch_dir`` without ``storage="memmap"``.
        TypeError: If ``reward_fn`` is not callable.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tbc.replay import make_her_buffer, sparse_goal_reward
        >>> rb = make_her_buffer(sparse_goal_reward, capacity=1000, batch_size=8)
        >>> T = 10
        >>> ag = torch.linspace(0, 1, T + 1).unsqueeze(-1).expand(T + 1, 2)
        >>> ep = TensorDict({"observation": torch.randn(T, 4), "desired_goal": torch.full((T, 2), 5.0),
        ...     "achieved_goal": ag[:-1], "action": torch.zeros(T, 2),
        ...     "next": {"observation": torch.randn(T, 4), "desired_goal": torch.full((T, 2), 5.0),
        ...              "achieved_goal": ag[1:], "reward": -torch.ones(T, 1),
        ...              "done": (torch.arange(T) == T - 1).unsqueeze(-1)}}, [T])
        >>> _ = rb.extend(ep)
        >>> batch = rb.sample()
        >>> bool((batch["desired_goal"] == batch["next", "desired_goal"]).all())
        True
    """
    if isinstance(capacity, bool) or not isinstance(capacity, int) or capacity < 1:
        raise ValueError(f"capacity must be a positive int, got {capacity!r}")
    if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
        raise ValueError(f"batch_size must be a positive int, got {batch_size!r}")
    if isinstance(her_ratio, bool) or not isinstance(her_ratio, (int, float)) or not 0 <= her_ratio <= 1:
        raise ValueError(f"her_ratio must be a float in [0, 1], got {her_ratio!r}")
    valid = tuple(s.value for s in HindsightStrategy)
    if strategy not in valid:
        raise ValueError(f"strategy must be one of {valid}, got {strategy!r}")
    if storage == "lazy":
        if scratch_dir is not None:
            raise ValueError("scratch_dir is only used with storage='memmap'")
        store = LazyTensorStorage(capacity, device="cpu" if device is None else device)
    elif storage == "memmap":
        store = LazyMemmapStorage(
            capacity,
            scratch_dir=None if scratch_dir is None else str(scratch_dir),
            device="cpu" if device is None else device,
        )
    else:
        raise ValueError(f"storage must be 'lazy' or 'memmap', got {storage!r}")
    if priority == "goal_motion":
        if "sampler" in kwargs:
            raise ValueError("priority='goal_motion' brings its own sampler; do not pass sampler")
        kwargs["sampler"] = ProportionalSampler(capacity)
        ag = unravel_key(achieved_goal_key)
        prev = ag[1:] if isinstance(ag, tuple) and ag[0] == "next" else None
        if not prev:
            raise ValueError("priority='goal_motion' needs a ('next', ...) achieved_goal_key, "
                             f"got {achieved_goal_key!r}")
        kwargs["priority_fn"] = GoalMotionPriority(motion_clip, achieved_goal_key=ag, done_key=end_key,
                                                   prev_achieved_goal_key=prev[0] if len(prev) == 1 else prev,
                                                   axis_weights=motion_axis_weights, floor=motion_floor)
    elif priority != "uniform":
        raise ValueError(f"priority must be 'uniform' or 'goal_motion', got {priority!r}")
    elif motion_axis_weights is not None or motion_floor is not None:
        raise ValueError(f"motion_axis_weights ({motion_axis_weights!r}) and motion_floor ({motion_floor!r}) "
                         "need priority='goal_motion'")
    from tbc.envs.factory import GoalReward

    if not isinstance(reward_fn, (GoalRewardFn, GoalReward)):  # both already read a TensorDict
        reward_fn = GoalRewardFn(reward_fn, achieved_goal_key=achieved_goal_key, goal_key=goal_key)
    return EpisodeHERReplayBuffer(
        reward_fn,
        her_ratio=float(her_ratio),
        strategy=strategy,
        goal_key=goal_key,
        achieved_goal_key=achieved_goal_key,
        reward_key=reward_key,
        end_key=end_key,
        storage=store,
        batch_size=batch_size,
        n_steps=n_steps,
        gamma=gamma,
        **kwargs,
    )


def sample_with_demos(
    agent_buffer: Any,
    demo_buffer: Any,
    agent_batch_size: int,
    demo_batch_size: int,
    *,
    is_demo_key: NestedKey = "is_demo",
) -> TensorDictBase:
    """Sample from an agent buffer and a demo buffer and concatenate, marking the demo rows.

    Both buffers relabel with HER at sample time (TBC relabels the demos too). The result has
    ``agent_batch_size`` agent rows (``is_demo`` False) followed by ``demo_batch_size`` demo rows
    (build the buffers with these batch sizes; TorchRL warns when ``sample(n)`` differs from it).

    Raises:
        ValueError: If a batch size is negative or both are 0.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import LazyTensorStorage, ReplayBuffer
        >>> from tbc.replay import sample_with_demos
        >>> a, d = ReplayBuffer(storage=LazyTensorStorage(10)), ReplayBuffer(storage=LazyTensorStorage(10))
        >>> _ = a.extend(TensorDict({"x": torch.zeros(5)}, [5]))
        >>> _ = d.extend(TensorDict({"x": torch.ones(5)}, [5]))
        >>> batch = sample_with_demos(a, d, 3, 2)
        >>> batch["is_demo"].tolist(), batch["x"].tolist()
        ([False, False, False, True, True], [0.0, 0.0, 0.0, 1.0, 1.0])
    """
    for name, value in (("agent_batch_size", agent_batch_size), ("demo_batch_size", demo_batch_size)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ValueError(f"{name} must be a non-negative int, got {value!r}")
    if agent_batch_size + demo_batch_size == 0:
        raise ValueError("agent_batch_size + demo_batch_size must be > 0")
    parts = []
    for rb, n, flag in ((agent_buffer, agent_batch_size, False), (demo_buffer, demo_batch_size, True)):
        if n:
            # sampling the buffer's own batch size avoids TorchRL's "conflicting batch_sizes" warning
            part = rb.sample() if getattr(rb, "_batch_size", None) == n else rb.sample(n)
            if "index" in part.keys():
                part = part.exclude("index")
            part.set(is_demo_key, torch.full(part.batch_size, flag, dtype=torch.bool, device=part.device))
            parts.append(part)
    return parts[0] if len(parts) == 1 else torch.cat(parts, 0)
