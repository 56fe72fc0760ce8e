"""Training the shared feature space: paired autoencoders + cyclic DTW realignment (thesis §4.2.2).

Procedure (one call of :func:`train_shared_space`):

1. Split the twin episodes 80/20 into train/validation *episodes* (seeded), fit the standardisers on
   the training steps only.
2. Initial alignment: linear time alignment (:func:`tbc.alignment.linear_path`: every step of the longer
   episode is paired with the step of the shorter one at the same relative time).
3. For each cycle: (re-)initialise the parameters (every cycle when ``reinit_each_cycle``, else only
   the first), train ``epochs_per_cycle`` epochs of Adam over all aligned pairs, evaluate on the
   validation episodes, score the cycle, then (with ``realign``, the default) realign the training
   episodes by exact DTW in the latent space of the model just trained (cost = mean squared latent
   difference). Without realignment, re-initialised cycles are restarts selected by their score.
4. Return the model of the best-scoring cycle.

Validation metrics per cycle (all on standardised features; reconstruction/cross errors are per-element
mean squared errors, ``sim`` is the mean squared latent distance summed over latent dims):

* ``val_recon_a`` / ``val_recon_b``: autoencoding error over all validation steps (alignment-free).
* ``val_cross_linear`` / ``val_sim_linear``: cross-decoding error ``(a->b + b->a) / 2`` and latent
  distance on the validation pairs of the *linear* alignment (a fixed reference across cycles).
* ``val_cross_dtw`` / ``val_sim_dtw``: the same on the validation pairs aligned by DTW in the latent
  space of the model being evaluated.
* ``val_cross`` = ``val_cross_dtw``; the default score is ``-val_cross``. A caller can pass
  ``select_fn(model) -> float`` (higher is better; the real pipeline passes zero-shot success).

Training metrics ``train_loss`` / ``train_recon_a`` / ``train_recon_b`` / ``train_sim`` (and ``train_cross``
when ``lambda_cross > 0``) are the last epoch's pair-weighted means of the loss terms exactly as
:meth:`PairedAutoencoder.loss_standardized` defines them (reconstruction *summed* over features, so
``train_recon_a / n_a`` is comparable with ``val_recon_a``, and ``train_cross`` with ``val_cross_linear``);
``train_loss_curve`` holds ``train_loss`` per epoch. Timings (``train_seconds``,
``train_pairs_per_second``, ``realign_seconds``, ``cycle_seconds``) are the only non-deterministic
entries of the history.

Example:
    >>> import numpy as np
    >>> from tbc.models import SharedSpaceConfig, train_shared_space
    >>> rng = np.random.default_rng(0)
    >>> eps_a = [rng.normal(size=(12, 3)) for _ in range(5)]
    >>> eps_b = [rng.normal(size=(9, 4)) for _ in range(5)]
    >>> cfg = SharedSpaceConfig(cycles=2, epochs_per_cycle=1, hidden=(8,), latent_dim=2)
    >>> result = train_shared_space(eps_a, eps_b, cfg, progress=False)
    >>> len(result.history), result.best_cycle in (0, 1)
    (2, True)
"""

from __future__ import annotations

import copy
import json
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm.auto import tqdm

from tbc._io import atomic_write_text
from tbc._version import __version__
from tbc.alignment import aligned_pairs, dtw_batch, linear_path
from tbc.models.paired_autoencoder import PairedAutoencoder, PairedLoss
from tbc.models.safe_io import atomic_save, digest
from tbc.models.shared_space_config import SharedSpaceConfig

__all__ = ["SharedSpaceConfig", "SharedSpaceResult", "make_features", "train_shared_space"]

CHECKPOINT_FORMAT = "tbc.SharedSpaceCheckpoint"
CHECKPOINT_FORMAT_VERSION = 1


@dataclass
class SharedSpaceResult:
    """What :func:`train_shared_space` returns.

    Attributes:
        model: The model of the best cycle (eval mode).
        best_cycle: Index of that cycle.
        best_score: Its score (higher is better).
        history: One dict of metrics per cycle (also written as JSON when asked).
        train_episodes: Indices of the training episodes.
        val_episodes: Indices of the validation episodes.
        train_paths: The alignment (one path per training episode) the best model was trained on.
    """

    model: PairedAutoencoder
    best_cycle: int
    best_score: float
    history: list[dict[str, Any]]
    train_episodes: np.ndarray
    val_episodes: np.ndarray
    train_paths: list[np.ndarray] = field(repr=False)


def make_features(observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
    """Per-step input features of one robot: observation ⊕ desired goal along the last axis.

    Raises:
        ValueError: If the leading (time) shapes differ.

    Example:
        >>> import numpy as np
        >>> from tbc.models import make_features
        >>> make_features(np.zeros((50, 25)), np.ones((50, 3))).shape
        (50, 28)
    """
    obs = np.asarray(observation)
    goal = np.asarray(desired_goal)
    if obs.shape[:-1] != goal.shape[:-1] or obs.ndim < 1:
        raise ValueError(
            f"observation {obs.shape} and desired_goal {goal.shape} must share their leading dimensions"
        )
    return np.concatenate([obs, goal], axis=-1)


# ----------------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------------
def _check_episodes(eps: Sequence[Any], name: str) -> list[np.ndarray]:
    out = []
    for e, x in enumerate(eps):
        a = np.asarray(x.detach().cpu().numpy() if hasattr(x, "detach") else x, dtype=np.float64)
        if a.ndim != 2 or a.shape[0] < 1:
            raise ValueError(f"{name}[{e}] must be a 2-D array [T >= 1, features], got shape {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"{name}[{e}] contains NaN or inf")
        out.append(a)
    dims = {a.shape[1] for a in out}
    if len(dims) > 1:
        raise ValueError(f"all episodes of {name} must have the same number of features, got {sorted(dims)}")
    return out


def _check_paths(paths: Sequence[np.ndarray], eps_a: list[np.ndarray], eps_b: list[np.ndarray]) -> list[np.ndarray]:
    """Validate one warping path per episode pair (start, end, monotone steps of at most one)."""
    if len(paths) != len(eps_a):
        raise ValueError(f"initial_paths must hold one path per episode pair ({len(eps_a)}), got {len(paths)}")
    out = []
    for k, (p, a, b) in enumerate(zip(paths, eps_a, eps_b, strict=True)):
        p = np.asarray(p, dtype=np.int64)
        steps = np.diff(p, axis=0) if p.ndim == 2 and len(p) > 1 else np.zeros((0, 2), np.int64)
        if (p.ndim != 2 or p.shape[1] != 2 or p[0].tolist() != [0, 0] or p[-1].tolist() != [len(a) - 1, len(b) - 1]
                or (steps < 0).any() or (steps > 1).any() or (steps.sum(axis=1) == 0).any()):
            raise ValueError(f"initial_paths[{k}] is not a warping path from (0, 0) to ({len(a) - 1}, {len(b) - 1}) "
                             f"advancing by 0 or 1 step per episode")
        out.append(p)
    return out


def _seed(*parts: int) -> int:
    return int(np.random.SeedSequence(list(parts)).generate_state(1, dtype=np.uint64)[0] % (2**63))


class _Split:
    """Concatenated standardised steps of a set of twin episodes."""

    def __init__(self, model: PairedAutoencoder, eps_a: list[np.ndarray], eps_b: list[np.ndarray]) -> None:
        self.len_a = np.array([len(x) for x in eps_a])
        self.len_b = np.array([len(x) for x in eps_b])
        with torch.no_grad():
            self.s_a = model.scaler_a(torch.as_tensor(np.concatenate(eps_a), dtype=torch.float32))
            self.s_b = model.scaler_b(torch.as_tensor(np.concatenate(eps_b), dtype=torch.float32))
        self.linear_paths = [linear_path(int(n), int(m)) for n, m in zip(self.len_a, self.len_b, strict=True)]

    @torch.no_grad()
    def latents(self, model: PairedAutoencoder) -> tuple[torch.Tensor, torch.Tensor]:
        return model.encoder_a(self.s_a), model.encoder_b(self.s_b)

    def dtw_paths(
        self, z_a: torch.Tensor, z_b: torch.Tensor, band: int | None, parallel: bool
    ) -> tuple[list, np.ndarray]:
        za = np.split(z_a.detach().cpu().double().numpy(), np.cumsum(self.len_a)[:-1])
        zb = np.split(z_b.detach().cpu().double().numpy(), np.cumsum(self.len_b)[:-1])
        return dtw_batch(za, zb, band=band, parallel=parallel, return_costs=True)

    @torch.no_grad()
    def pair_metrics(
        self, model: PairedAutoencoder, z_a: torch.Tensor, z_b: torch.Tensor, paths: list
    ) -> dict[str, float]:
        ia, ib = (torch.as_tensor(i) for i in aligned_pairs(paths))
        za, zb = z_a[ia], z_b[ib]
        cross_ab = (model.decoder_b(za) - self.s_b[ib]).pow(2).mean()
        cross_ba = (model.decoder_a(zb) - self.s_a[ia]).pow(2).mean()
        return {
            "cross": float((cross_ab + cross_ba) / 2),
            "cross_a_to_b": float(cross_ab),
            "cross_b_to_a": float(cross_ba),
            "sim": float((za - zb).pow(2).sum(-1).mean()),
        }


def _save_checkpoint(path: Path, body: dict[str, Any]) -> None:
    payload = {"format": CHECKPOINT_FORMAT, "format_version": CHECKPOINT_FORMAT_VERSION,
               "tbc_version": __version__, "body": body}
    payload["sha256"] = digest(body)
    atomic_save(payload, path)


def _load_checkpoint(path: Path, identity: dict[str, Any], cycles: int) -> dict[str, Any]:
    """Read and check a shared-space checkpoint; every error names the file and what is wrong."""
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - truncated zip, random bytes, pickle errors ...
        raise ValueError(f"{path}: cannot read the shared-space checkpoint (truncated or corrupt?): "
                         f"{type(e).__name__}: {e}") from e
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        raise ValueError(f"{path}: not a tbc shared-space checkpoint (format {found!r}, expected {CHECKPOINT_FORMAT!r})")
    version = payload.get("format_version")
    if not isinstance(version, int) or version > CHECKPOINT_FORMAT_VERSION:
        raise ValueError(f"{path}: checkpoint format version {version!r} is not supported (this tbc {__version__} "
                         f"reads <= {CHECKPOINT_FORMAT_VERSION}); written by tbc {payload.get('tbc_version')!r}")
    body = payload.get("body")
    if not isinstance(body, dict):
        raise ValueError(f"{path}: inconsistent shared-space checkpoint: no body")
    try:
        actual = digest(body)
    except TypeError as e:
        raise ValueError(f"{path}: inconsistent shared-space checkpoint: {e}") from e
    if actual != payload.get("sha256"):
        raise ValueError(f"{path}: checksum mismatch: the checkpoint's content differs from what was written (corrupt file)")
    if body.get("config") != identity["config"]:
        saved, now = json.loads(body.get("config") or "{}"), json.loads(identity["config"])
        diff = sorted(k for k in set(saved) | set(now) if saved.get(k) != now.get(k))
        detail = ", ".join(f"{k}: {saved.get(k)!r} in the file, {now.get(k)!r} now" for k in diff)
        raise ValueError(f"{path}: checkpoint of a different SharedSpaceConfig ({detail}); use another path")
    if body.get("layout") != identity["layout"]:
        raise ValueError(f"{path}: checkpoint of a different layout / robot pair "
                         f"({body.get('layout')!r} in the file, {identity['layout']!r} now); use another path")
    if body.get("data_sha256") != identity["data_sha256"]:
        raise ValueError(f"{path}: checkpoint of different twin episodes (data checksum differs); use another path")
    missing = {"cycles_done", "model", "optimizer", "history", "best_score", "best_cycle", "best_state",
               "best_paths", "train_paths"} - set(body)
    if missing:
        raise ValueError(f"{path}: inconsistent shared-space checkpoint: missing {sorted(missing)}")
    if not 1 <= int(body["cycles_done"]) <= cycles or len(body["history"]) != int(body["cycles_done"]):
        raise ValueError(f"{path}: inconsistent shared-space checkpoint: {body['cycles_done']} cycles done, "
                         f"{len(body['history'])} in its history, {cycles} configured")
    return body


# ----------------------------------------------------------------------------------------------------
# training
# ----------------------------------------------------------------------------------------------------
def _offset_weights(weight: float, slices: Any, n_a: int, n_b: int) -> tuple[torch.Tensor | None, torch.Tensor | None]:
    """Per-feature loss weights of both robots: ``weight`` on each object-offset slice, 1 elsewhere."""
    if weight == 1.0:
        return None, None
    if slices is None:
        raise ValueError(f"SharedSpaceConfig.offset_weight={weight!r} needs offset_slices (where each robot's "
                         "object-offset features are); tbc.pipeline.fit_shared_space passes the robots' own")
    out = []
    for name, sl, n in (("a", slices[0], n_a), ("b", slices[1], n_b)):
        try:
            start, stop = (int(v) for v in sl)
        except (TypeError, ValueError):
            raise ValueError(f"offset_slices[{name!r}] must be (start, stop), got {sl!r}") from None
        if not 0 <= start < stop <= n:
            raise ValueError(f"offset_slices of robot {name} must satisfy 0 <= start < stop <= {n}, got {sl!r}")
        w = torch.ones(n)
        w[start:stop] = float(weight)
        out.append(w)
    return out[0], out[1]


def train_shared_space(
    episodes_a: Sequence[np.ndarray],
    episodes_b: Sequence[np.ndarray],
    config: SharedSpaceConfig | None = None,
    *,
    layout: Mapping[str, Any] | None = None,
    select_fn: Callable[[PairedAutoencoder], float] | None = None,
    history_path: str | os.PathLike | None = None,
    checkpoint_path: str | os.PathLike | None = None,
    progress: bool = True,
    initial_paths: Sequence[np.ndarray] | None = None,
    offset_slices: tuple[tuple[int, int], tuple[int, int]] | None = None,
) -> SharedSpaceResult:
    """Learn the shared feature space from twin episodes (see the module docstring for the procedure).

    Args:
        episodes_a: Robot a's episodes, each ``[T_a, n_a]`` raw features (observation ⊕ desired goal).
        episodes_b: Robot b's twin episodes, each ``[T_b, n_b]``, same count and order.
        config: Hyper-parameters (default :class:`SharedSpaceConfig`).
        layout: Observation layout stored in the model (see :class:`PairedAutoencoder`).
        select_fn: ``select_fn(model) -> float`` scoring a trained cycle's model (higher is better),
            called in eval mode; default ``-val_cross``. Ties keep the earlier cycle.
        history_path: If given, the JSON history is (re)written there after every cycle.
        checkpoint_path: If given, everything needed to go on (weights, optimiser, alignment, best
            cycle so far, history) is written there atomically after every cycle, and an existing
            checkpoint of the same config, data and layout is resumed: a run killed at any point
            continues at the first unfinished cycle and returns bit-identical weights and the same
            history (timings aside) as an uninterrupted run.
        progress: Show a tqdm progress bar over epochs.
        initial_paths: One warping path per episode pair (``[k, 2]``, from ``(0, 0)`` to the two
            episodes' last steps), required by ``initial_alignment="phases"`` and refused otherwise.
        offset_slices: ``((start, stop) of robot a, (start, stop) of robot b)``: where each robot's
            object-offset features sit in its feature vector, weighted ``config.offset_weight`` in training;
            required when that weight is not 1.

    Returns:
        A :class:`SharedSpaceResult`; the same seed and data give the same result.

    Raises:
        ValueError: On mismatched or malformed episodes, fewer than 2 episode pairs, a score that is
            not a finite number, or a ``checkpoint_path`` that is unreadable, corrupt or of another
            config, data set or layout (the message names the file and what differs).
        TypeError: If ``select_fn`` is not callable.

    Example:
        >>> import numpy as np
        >>> from tbc.models import SharedSpaceConfig, train_shared_space
        >>> eps = [np.random.default_rng(i).normal(size=(10, 2)) for i in range(4)]
        >>> res = train_shared_space(eps, eps, SharedSpaceConfig(cycles=1, epochs_per_cycle=2), progress=False)
        >>> sorted(k for k in res.history[0] if k.startswith("val_cross") and k.count("_") < 3)
        ['val_cross', 'val_cross_dtw', 'val_cross_linear']
    """
    cfg = config if config is not None else SharedSpaceConfig()
    if not isinstance(cfg, SharedSpaceConfig):
        raise TypeError(f"config must be a SharedSpaceConfig, got {type(cfg).__name__}")
    if select_fn is not None and not callable(select_fn):
        raise TypeError(f"select_fn must be callable, got {type(select_fn).__name__}")
    eps_a = _check_episodes(episodes_a, "episodes_a")
    eps_b = _check_episodes(episodes_b, "episodes_b")
    if len(eps_a) != len(eps_b):
        raise ValueError(
            f"episodes_a and episodes_b must hold the same number of episodes, got {len(eps_a)} and {len(eps_b)}"
        )
    n_eps = len(eps_a)
    if n_eps < 2:
        raise ValueError(f"need at least 2 twin episodes (train + validation), got {n_eps}")

    # --- split (episodes), model, standardisers fitted on the training split only
    perm = np.random.default_rng(_seed(cfg.seed, 0)).permutation(n_eps)
    n_val = min(max(1, int(round(cfg.val_fraction * n_eps))), n_eps - 1)
    val_idx, train_idx = np.sort(perm[:n_val]), np.sort(perm[n_val:])
    tr_a, tr_b = [eps_a[i] for i in train_idx], [eps_b[i] for i in train_idx]
    va_a, va_b = [eps_a[i] for i in val_idx], [eps_b[i] for i in val_idx]
    model = PairedAutoencoder(
        eps_a[0].shape[1],
        eps_b[0].shape[1],
        hidden=cfg.hidden,
        latent_dim=cfg.latent_dim,
        activation=cfg.activation,
        std_floor=cfg.std_floor,
        layout=layout,
    )
    model.fit_scalers(np.concatenate(tr_a), np.concatenate(tr_b))
    weights_a, weights_b = _offset_weights(cfg.offset_weight, offset_slices, model.n_a, model.n_b)
    train, val = _Split(model, tr_a, tr_b), _Split(model, va_a, va_b)
    train_paths = train.linear_paths
    if (initial_paths is not None) != (cfg.initial_alignment == "phases"):
        raise ValueError(f"initial_paths must be given exactly when initial_alignment is 'phases' "
                         f"(initial_alignment={cfg.initial_alignment!r}, initial_paths "
                         f"{'given' if initial_paths is not None else 'not given'})")
    if initial_paths is not None:
        initial = _check_paths(initial_paths, eps_a, eps_b)
        train_paths = [initial[i] for i in train_idx]

    history: list[dict[str, Any]] = []
    best_score, best_cycle, best_state, best_paths = -math.inf, -1, None, train_paths
    record: dict[str, Any] = {
        "tbc_version": __version__,
        "config": asdict(cfg),
        "layout": model.layout,
        "train_episodes": train_idx.tolist(),
        "val_episodes": val_idx.tolist(),
        "cycles": history,
    }
    optimizer = None
    start_cycle = 0
    ckpt = None if checkpoint_path is None else Path(checkpoint_path)
    identity: dict[str, Any] = {}
    if ckpt is not None:
        data = {"a": eps_a, "b": eps_b, **({} if initial_paths is None else {"paths": list(initial)})}
        identity = {"config": json.dumps(asdict(cfg), sort_keys=True), "layout": model.layout,
                    "data_sha256": digest(data)}
        if ckpt.exists():
            state = _load_checkpoint(ckpt, identity, cfg.cycles)
            model.load_state_dict(state["model"])
            optimizer = torch.optim.Adam(model.parameters(), lr=cfg.lr)
            optimizer.load_state_dict(state["optimizer"])
            history.extend(state["history"])
            best_score, best_cycle, best_state = float(state["best_score"]), int(state["best_cycle"]), state["best_state"]
            best_paths = [p.numpy() for p in state["best_paths"]]
            train_paths = [p.numpy() for p in state["train_paths"]]
            start_cycle = int(state["cycles_done"])
            record["best_cycle"], record["best_score"] = best_cycle, best_score
    bar = tqdm(
        total=cfg.cycles * cfg.epochs_per_cycle, disable=not progress, desc="shared space", unit="epoch",
        initial=start_cycle * cfg.epochs_per_cycle,
    )
    try:
        for cycle in range(start_cycle, cfg.cycles):
            t_cycle = time.perf_counter()
            if cycle == 0 or cfg.reinit_each_cycle:
                with torch.random.fork_rng(devices=[]):
                    torch.manual_seed(_seed(cfg.seed, 1, cycle))
                    model.reset_parameters()
                optimizer = torch.optim.Adam(model.parameters(), lr=cfg.lr)
            assert optimizer is not None  # set in cycle 0
            ia, ib = (torch.as_tensor(i) for i in aligned_pairs(train_paths))
            n_pairs = len(ia)
            gen = torch.Generator().manual_seed(_seed(cfg.seed, 2, cycle))
            model.train()
            curve: list[float] = []
            t_train = time.perf_counter()
            n_terms = len(PairedLoss._fields) - (cfg.lambda_cross <= 0)  # no cross term without its weight
            for _epoch in range(cfg.epochs_per_cycle):
                order = torch.randperm(n_pairs, generator=gen)
                sums = torch.zeros(n_terms, dtype=torch.float64)
                for start in range(0, n_pairs, cfg.batch_size):
                    sel = order[start : start + cfg.batch_size]
                    terms = model.loss_standardized(
                        train.s_a[ia[sel]], train.s_b[ib[sel]], lambda_sim=cfg.lambda_sim,
                        lambda_cross=cfg.lambda_cross, weights_a=weights_a, weights_b=weights_b,
                    )
                    optimizer.zero_grad(set_to_none=True)
                    terms.total.backward()
                    optimizer.step()
                    sums += torch.stack([t.detach() for t in terms if t is not None]).double() * len(sel)
                epoch_means = (sums / n_pairs).tolist()
                curve.append(epoch_means[0])
                bar.update(1)
                bar.set_postfix(cycle=cycle, loss=f"{epoch_means[0]:.4f}")
            train_seconds = time.perf_counter() - t_train

            # --- validation
            model.eval()
            with torch.no_grad():
                vz_a, vz_b = val.latents(model)
                rec_a = float((model.decoder_a(vz_a) - val.s_a).pow(2).mean())
                rec_b = float((model.decoder_b(vz_b) - val.s_b).pow(2).mean())
                lin = val.pair_metrics(model, vz_a, vz_b, val.linear_paths)
                val_dtw_paths, _ = val.dtw_paths(vz_a, vz_b, cfg.dtw_band, cfg.dtw_parallel)
                dtw = val.pair_metrics(model, vz_a, vz_b, val_dtw_paths)
            metrics: dict[str, Any] = {
                "cycle": cycle,
                "n_train_pairs": int(n_pairs),
                "train_loss": epoch_means[0],
                "train_recon_a": epoch_means[1],
                "train_recon_b": epoch_means[2],
                "train_sim": epoch_means[3],
                **({"train_cross": epoch_means[4]} if cfg.lambda_cross > 0 else {}),
                "train_loss_curve": curve,
                "train_seconds": train_seconds,
                "train_pairs_per_second": n_pairs * cfg.epochs_per_cycle / max(train_seconds, 1e-9),
                "val_recon_a": rec_a,
                "val_recon_b": rec_b,
                "val_cross_linear": lin["cross"],
                "val_sim_linear": lin["sim"],
                "val_cross_dtw": dtw["cross"],
                "val_cross_dtw_a_to_b": dtw["cross_a_to_b"],
                "val_cross_dtw_b_to_a": dtw["cross_b_to_a"],
                "val_sim_dtw": dtw["sim"],
                "val_cross": dtw["cross"],
            }
            state = copy.deepcopy(model.state_dict())
            if select_fn is not None:
                raw = select_fn(model)
                if (
                    isinstance(raw, bool)
                    or not isinstance(raw, (int, float, np.number))
                    or not math.isfinite(float(raw))
                ):
                    raise ValueError(f"select_fn must return a finite number, got {raw!r} at cycle {cycle}")
                score = float(raw)
            else:
                score = -metrics["val_cross"]
            metrics["score"] = score
            if score > best_score:
                best_score, best_cycle, best_state, best_paths = score, cycle, state, train_paths

            # --- realign the training episodes in the latent space of this cycle's model
            if cfg.realign and cycle + 1 < cfg.cycles:
                t_dtw = time.perf_counter()
                z_a, z_b = train.latents(model)
                train_paths, costs = train.dtw_paths(z_a, z_b, cfg.dtw_band, cfg.dtw_parallel)
                metrics["realign_seconds"] = time.perf_counter() - t_dtw
                metrics["realign_cost_mean"] = float(np.mean(costs))
                metrics["realign_pairs"] = int(sum(len(p) for p in train_paths))
            metrics["cycle_seconds"] = time.perf_counter() - t_cycle
            history.append(metrics)
            record["best_cycle"], record["best_score"] = best_cycle, best_score
            if history_path is not None:
                atomic_write_text(json.dumps(record, indent=1), history_path)
            if ckpt is not None:
                _save_checkpoint(ckpt, {
                    **identity, "cycles_done": cycle + 1, "model": model.state_dict(),
                    "optimizer": optimizer.state_dict(), "history": history, "best_score": best_score,
                    "best_cycle": best_cycle, "best_state": best_state,
                    "best_paths": [torch.as_tensor(p) for p in best_paths],
                    "train_paths": [torch.as_tensor(p) for p in train_paths],
                })
    finally:
        bar.close()

    model.load_state_dict(best_state)
    model.eval()
    return SharedSpaceResult(
        model=model,
        best_cycle=best_cycle,
        best_score=best_score,
        history=history,
        train_episodes=train_idx,
        val_episodes=val_idx,
        train_paths=best_paths,
    )
