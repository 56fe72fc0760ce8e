"""Twin-dataset generation on TorchRL collectors: one env step = one twin attempt.

:class:`TwinAttemptEnv` is a TorchRL env whose every step runs one attempt of
:func:`tbc.data.generate_twins` (both scripted teachers, the same task spec) and returns both episodes
padded to the envs' episode length, with the outcome. Worker ``w`` of ``W`` runs the attempts of
chunks ``start + b * W + w`` (``b`` = batch), ``chunk_size`` steps per batch, with the same per-attempt
seeding and per-chunk teachers as the process pool, so the dataset is identical whatever the backend.
:func:`collect_twin_chunks` drives it with a collector from :func:`tbc.collectors.make_collector`
(``"single"``, ``"multisync"`` or ``"ray"``) and yields one finished chunk at a time.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs import EnvBase

__all__ = ["TwinAttemptEnv", "collect_twin_chunks"]

_KEYS = ("observation", "achieved_goal", "desired_goal", "phase", "action", "success")


class TwinAttemptEnv(EnvBase):
    """A TorchRL env whose step runs one twin attempt (see the module notes); the action is ignored.

    Each step writes ``attempt`` (index, ``-1`` past the attempt limit), ``outcome`` (index into
    ``("kept", "rejected_spec", "failed_teacher", "failed_student", "failed_both")``, ``-1`` for no
    attempt) and, per role (``teacher``, ``student``), the episode padded to ``max_episode_steps + 1``
    states with its ``length``.

    Args:
        config: A :class:`tbc.data.TwinConfig`.
        worker: This worker's index.
        num_workers: Number of workers sharing the chunks.
        start_chunk: First chunk of worker 0.

    Example:
        >>> from tbc.collectors.twin_env import TwinAttemptEnv
        >>> from tbc.data import TwinConfig
        >>> env = TwinAttemptEnv(TwinConfig("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0",
        ...                                 n_episodes=1, chunk_size=2), 0, 1, 0)
        >>> out = env.rollout(2)
        >>> out["next", "attempt"].tolist(), out["next", "teacher", "observation"].shape
        ([0, 1], torch.Size([2, 51, 25]))
    """

    def __init__(self, config: Any, worker: int, num_workers: int, start_chunk: int) -> None:
        from tbc.data.twins import _chunk_setup

        if not 0 <= worker < num_workers:
            raise ValueError(f"worker must be in [0, {num_workers}), got {worker!r}")
        super().__init__(device="cpu", batch_size=torch.Size([]))
        self.config, self.worker, self.num_workers, self.start_chunk = config, worker, num_workers, start_chunk
        self._steps = 0
        self._chunk = None
        envs, _, _ = _chunk_setup(config, start_chunk)
        roles = {}
        for role, env in envs.items():
            length = env.spec.max_episode_steps + 1
            obs = env.observation_space
            dtype = {k: torch.from_numpy(np.zeros(0, dtype=obs[k].dtype)).dtype for k in obs.spaces}
            roles[role] = Composite(
                observation=Unbounded((length, *obs["observation"].shape), dtype=dtype["observation"]),
                achieved_goal=Unbounded((length, *obs["achieved_goal"].shape), dtype=dtype["achieved_goal"]),
                desired_goal=Unbounded((length, *obs["desired_goal"].shape), dtype=dtype["desired_goal"]),
                phase=Unbounded((length,), dtype=torch.int64),
                action=Unbounded((length - 1, *env.action_space.shape), dtype=torch.float32),
                success=Unbounded((length - 1,), dtype=torch.float64),
                length=Unbounded((), dtype=torch.int64),
            )
        self.observation_spec = Composite(attempt=Unbounded((), dtype=torch.int64),
                                          outcome=Unbounded((), dtype=torch.int64), **roles)
        self.action_spec = Unbounded((1,), dtype=torch.float32)
        self.reward_spec = Unbounded((1,), dtype=torch.float32)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        out = self.observation_spec.zero()
        out.update(self.full_done_spec.zero())
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        from tbc.data.twins import _OUTCOMES, _attempt, _chunk_setup

        cfg = self.config
        batch, j = divmod(self._steps, cfg.chunk_size)
        self._steps += 1
        chunk = self.start_chunk + batch * self.num_workers + self.worker
        k = chunk * cfg.chunk_size + j
        out = self.observation_spec.zero()
        out.set("attempt", torch.tensor(-1))
        out.set("outcome", torch.tensor(-1))
        if k < cfg.attempts_limit:
            if self._chunk != chunk:  # the pool also makes fresh teachers per chunk (seed + chunk)
                self._setup, self._chunk = _chunk_setup(cfg, chunk), chunk
            outcome, eps = _attempt(cfg, *self._setup, k)
            out.set("attempt", torch.tensor(k))
            out.set("outcome", torch.tensor(_OUTCOMES.index(outcome)))
            for role, ep in (eps or {}).items():
                part = out.get(role)
                part.set("length", torch.tensor(len(ep["observation"])))
                for key in _KEYS:
                    value = torch.from_numpy(np.ascontiguousarray(ep[key]))
                    part.get(key)[: len(value)] = value
        out.set("reward", torch.zeros(1))
        out.update(self.full_done_spec.zero())
        return out

    def _set_seed(self, seed: int | None) -> None:
        return None  # every attempt is seeded from its index


def _make_env(config: Any, worker: int, num_workers: int, start_chunk: int) -> TwinAttemptEnv:
    from tbc.threads import limit_threads

    limit_threads(1)
    return TwinAttemptEnv(config, worker, num_workers, start_chunk)


def _row_to_chunk(row: TensorDictBase) -> tuple[TensorDict | None, dict[str, int]]:
    """One worker's batch (one chunk) -> the chunk's kept episodes and counts, as the pool makes them."""
    from tbc.data.twins import _OUTCOMES, _count, _new_counts, _pack_chunk

    counts, attempts, kept = _new_counts(), [], {"teacher": [], "student": []}
    nxt = row.get("next")
    for i, code in enumerate(nxt.get("outcome").tolist()):
        if code < 0:
            continue
        _count(counts, _OUTCOMES[code])
        if _OUTCOMES[code] == "kept":
            attempts.append(int(nxt.get("attempt")[i]))
            for role in kept:
                part = nxt.get(role)[i]
                n = int(part.get("length"))
                kept[role].append({key: part.get(key)[: n - 1 if key in ("action", "success") else n].numpy()
                                   for key in _KEYS})
    return _pack_chunk(attempts, kept), counts


def collect_twin_chunks(config: Any, start_chunk: int, *, backend: str = "single",
                        ray_address: str | None = None) -> Iterator[tuple[int, TensorDict | None, dict[str, int]]]:
    """Yield ``(chunk, kept episodes or None, counts)`` for chunks ``start_chunk, start_chunk + 1, ...``.

    Runs ``config.workers`` :class:`TwinAttemptEnv` workers on a TorchRL collector; stops at the attempt
    limit, or when the caller stops iterating (the collector is shut down either way).

    Args:
        config: A :class:`tbc.data.TwinConfig`.
        start_chunk: First chunk to generate.
        backend: ``"single"`` (needs ``config.workers == 1``), ``"multisync"`` or ``"ray"``.
        ray_address: Ray cluster to join (``backend="ray"``).

    Example:
        >>> from tbc.collectors.twin_env import collect_twin_chunks
        >>> from tbc.data import TwinConfig
        >>> cfg = TwinConfig("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0", n_episodes=1,
        ...                  chunk_size=2, max_attempts=2)
        >>> [(chunk, counts["attempts"]) for chunk, _, counts in collect_twin_chunks(cfg, 0)]
        [(0, 2)]
    """
    from tbc.collectors import make_collector

    n_workers = config.workers
    n_chunks = -(-config.attempts_limit // config.chunk_size)
    fns = [functools.partial(_make_env, config, w, n_workers, start_chunk) for w in range(n_workers)]
    collector = make_collector(fns if n_workers > 1 else fns[0], None,
                               frames_per_batch=config.chunk_size * n_workers, backend=backend,
                               num_workers=n_workers, ray_address=ray_address)
    try:
        next_chunk = start_chunk
        for batch in collector:
            rows = batch.unsqueeze(0) if batch.batch_dims == 1 else batch
            for row in rows:
                if next_chunk >= n_chunks:
                    return
                yield (next_chunk, *_row_to_chunk(row))
                next_chunk += 1
    finally:
        collector.shutdown()
