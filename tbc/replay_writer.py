"""Writing collector batches into a replay buffer one whole episode at a time (:class:`EpisodeWriter`).

HER finds episodes from their ends in a 1-D storage, so every episode must be stored contiguously; see the
notes of :mod:`tbc.replay`, which re-exports the writer.
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

__all__ = ["EpisodeWriter"]


class EpisodeWriter:
    """Write collector batches into a replay buffer one whole episode at a time.

    Each env's steps are kept aside until its episode ends (``done_key`` is ``True``), then the
    episode is written contiguously, so episodes of different envs never interleave in the buffer and
    are never cut at batch ends. Steps are grouped per trajectory by ``traj_key`` (written by TorchRL
    collectors, so batches of a ``MultiAsyncCollector`` work too) or, when the batch has no such
    entry, per row of the batch (the env index, which must then be the same in every batch).

    Do not combine with ``Collector(..., set_truncated=True)``: it marks every batch end as done and
    the episodes would be written in pieces.

    Args:
        buffer: Any TorchRL replay buffer (e.g. from :func:`~tbc.replay.make_her_buffer`).
        done_key: Episode-end key. Defaults to ``("next", "done")``.
        traj_key: Trajectory-id key; ``None`` to always group by row. Defaults to
            ``("collector", "traj_ids")``.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import LazyTensorStorage, ReplayBuffer
        >>> from tbc.replay import EpisodeWriter
        >>> rb = ReplayBuffer(storage=LazyTensorStorage(100))
        >>> writer = EpisodeWriter(rb)
        >>> done = torch.zeros(2, 4, 1, dtype=torch.bool)
        >>> done[0, 1] = done[1, 3] = True
        >>> batch = TensorDict({"x": torch.arange(8).reshape(2, 4), "next": {"done": done}}, [2, 4])
        >>> writer.extend(batch), writer.pending_frames
        (6, 2)
        >>> rb[:]["x"].tolist()
        [0, 1, 4, 5, 6, 7]
    """

    def __init__(
        self,
        buffer: Any,
        *,
        done_key: NestedKey = ("next", "done"),
        traj_key: NestedKey | None = ("collector", "traj_ids"),
    ) -> None:
        if not hasattr(buffer, "extend"):
            raise TypeError(f"buffer must be a replay buffer with .extend(), got {type(buffer).__name__}")
        self.buffer = buffer
        self.done_key = done_key
        self.traj_key = traj_key
        self._pending: dict[Any, list[TensorDictBase]] = {}

    @property
    def pending_frames(self) -> int:
        """Number of steps of unfinished episodes held back."""
        return sum(piece.shape[0] for pieces in self._pending.values() for piece in pieces)

    def _flat(self, value: torch.Tensor, batch_shape: torch.Size) -> torch.Tensor:
        return value.reshape(*batch_shape, -1)[..., 0]

    def extend(self, batch: TensorDictBase) -> int:
        """Write the finished episodes in ``batch`` (shape ``[T]`` or ``[*envs, T]``, time last).

        Returns:
            The number of transitions written now.

        Raises:
            ValueError: If ``batch`` has no batch dimension or lacks ``done_key``.
        """
        if batch.batch_dims < 1:
            raise ValueError(f"batch must have a time dimension, got batch_size {tuple(batch.batch_size)}")
        if batch.get(self.done_key, None) is None:
            raise ValueError(f"batch has no {self.done_key!r} entry")
        rows = batch.reshape(-1, batch.shape[-1]) if batch.batch_dims > 1 else batch.unsqueeze(0)
        n_rows, length = rows.shape
        done = self._flat(rows.get(self.done_key), rows.shape).bool()
        traj = None
        if self.traj_key is not None and rows.get(self.traj_key, None) is not None:
            traj = self._flat(rows.get(self.traj_key), rows.shape)
        cut = done.clone()
        if traj is not None:  # a new trajectory id also starts a segment
            cut[:, :-1] |= traj[:, 1:] != traj[:, :-1]
        flat = rows.reshape(-1)
        whole: list[torch.Tensor] = []  # episodes entirely inside this batch: flat indices
        joined: list[tuple[list[TensorDictBase], torch.Tensor, bool]] = []  # (earlier pieces, indices, mark)
        tails: list[tuple[Any, list[TensorDictBase], torch.Tensor]] = []
        cut_list, done_list = cut.tolist(), done.tolist()
        for i in range(n_rows):
            ends = [j + 1 for j, c in enumerate(cut_list[i]) if c]
            starts = [0, *ends]
            if not ends or ends[-1] != length:
                ends.append(length)
            for start, end in zip(starts, ends, strict=False):
                key = ("traj", int(traj[i, start])) if traj is not None else ("row", i)
                pending = self._pending.pop(key, [])
                idx = torch.arange(i * length + start, i * length + end)
                if done_list[i][end - 1]:
                    if pending:
                        joined.append((pending, idx, False))
                    else:
                        whole.append(idx)
                elif end < length:  # the trajectory id changed without a done flag
                    joined.append((pending, idx, True))
                else:
                    tails.append((key, pending, idx))
        finished: list[TensorDictBase] = []
        if whole:
            finished.append(flat[torch.cat(whole)])
        for pending, idx, mark in joined:
            episode = torch.cat([*pending, flat[idx]], 0)
            finished.append(self._mark_done(episode) if mark else episode)
        for key, pending, idx in tails:
            self._pending[key] = [*pending, flat[idx]]
        return self._write(finished)

    def _mark_done(self, episode: TensorDictBase) -> TensorDictBase:
        episode = episode.clone()
        last = episode[-1]
        for key in (self.done_key, self._sibling("truncated")):
            value = last.get(key, None)
            if value is not None:
                value.fill_(True)
        return episode

    def _sibling(self, name: str) -> NestedKey:
        if isinstance(self.done_key, tuple):
            return (*self.done_key[:-1], name)
        return name

    def _write(self, episodes: list[TensorDictBase]) -> int:
        if not episodes:
            return 0
        data = episodes[0] if len(episodes) == 1 else torch.cat(episodes, 0)
        capacity = getattr(getattr(self.buffer, "_storage", None), "max_size", None)
        if capacity is not None:
            ends = data.get(self.done_key).reshape(data.shape[0], -1)[:, 0].nonzero().squeeze(-1)
            lengths = torch.diff(ends, prepend=torch.tensor([-1])) if len(ends) else torch.tensor([data.shape[0]])
            if int(lengths.max()) > capacity:
                raise ValueError(f"an episode of {int(lengths.max())} steps does not fit a buffer of {capacity}")
        self.buffer.extend(data)
        return data.shape[0]

    def flush(self) -> int:
        """Write the unfinished episodes, their last step marked done (and truncated, if present).

        Returns:
            The number of transitions written.
        """
        episodes = [self._mark_done(torch.cat(pieces, 0)) for pieces in self._pending.values()]
        self._pending.clear()
        return self._write(episodes)
