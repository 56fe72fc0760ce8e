"""Zero-shot evaluation and demo collection that survive a kill: progress on disk, resumed where it stopped.

Both run translated episodes seed by seed and write what they have done every ``flush_every`` episodes
(a temp file, then a rename: a kill leaves the last complete write). Called again with the same arguments
they skip the episodes already on disk, so an interrupted run ends with exactly the result of an
uninterrupted one (translated episodes are deterministic in their seed). A progress file made with other
seeds or another translation is refused, not mixed in.

Example:
    >>> import tempfile, pathlib, torch
    >>> from tbc.models import PairedAutoencoder
    >>> from tbc.pipeline import build_translator
    >>> from tbc.pipeline.resumable import evaluate_translation
    >>> ae = PairedAutoencoder(28, 28)
    >>> _ = ae.fit_scalers(torch.randn(50, 28), torch.randn(50, 28))
    >>> tr = build_translator("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0", ae)
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "zs.json"
    >>> res = evaluate_translation(tr, range(2), path, progress=False)
    >>> res["episodes"], evaluate_translation(tr, range(2), path, progress=False) == res
    (2, True)
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from tbc._io import atomic_write_text
from tbc.pipeline.demos import DemoSet
from tbc.pipeline.transfer import Translator

__all__ = ["collect_demos_resumable", "evaluate_translation"]


def _seed_list(seeds: range | list[int]) -> list[int]:
    out = [int(s) for s in seeds]
    if not out:
        raise ValueError("seeds must name at least one episode seed")
    if any(s < 0 for s in out):
        raise ValueError(f"seeds must be non-negative, got {min(out)}")
    return out


def _load_progress(path: Path, identity: dict[str, Any]) -> dict[str, Any] | None:
    if not path.exists():
        return None
    try:
        saved = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: unreadable progress file ({err}); move it away to start again") from err
    if saved.get("identity") != identity:
        raise ValueError(f"{path} was written for other seeds or another translation "
                         f"({saved.get('identity')} there, {identity} here); use another folder")
    return saved


def evaluate_translation(translator: Translator, seeds: range | list[int], path: str | os.PathLike, *,
                         identity: dict[str, Any] | None = None, flush_every: int = 10,
                         progress: bool = True) -> dict[str, Any]:
    """Zero-shot success of ``translator`` over ``seeds``, resumable through the JSON file ``path``.

    Args:
        translator: The teacher -> student translator.
        seeds: Episode seeds (held-out seeds for a reported figure).
        path: Progress and result file (JSON). Holds per-episode rows while running and the summary at the end.
        identity: Anything that must match for a resume (e.g. the translation's settings); the seeds always do.
        flush_every: Episodes between writes.
        progress: Show a tqdm bar.

    Returns:
        ``{"episodes", "success", "success_any", "min_grip_object_distance", "rows"}`` where ``rows`` holds
        ``[seed, success, success_any, min_grip_object_distance]`` per episode.

    Raises:
        ValueError: On empty or negative seeds, or a progress file of other seeds or another identity.
    """
    from tqdm import tqdm

    seed_list = _seed_list(seeds)
    ident = {"seeds": [seed_list[0], len(seed_list)], **(identity or {})}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    saved = _load_progress(path, ident)
    rows: list[list[float]] = [] if saved is None else saved["rows"]
    done = len(rows)
    if done > len(seed_list) or [int(r[0]) for r in rows] != seed_list[:done]:
        raise ValueError(f"{path}: its episodes are not a prefix of the seeds asked for; use another folder")

    def write(final: bool) -> dict[str, Any]:
        doc: dict[str, Any] = {"identity": ident, "rows": rows, "complete": final}
        if final:
            arr = np.asarray([r[1:] for r in rows], dtype=float)
            doc.update(episodes=len(rows), success=float(arr[:, 0].mean()), success_any=float(arr[:, 1].mean()),
                       min_grip_object_distance=float(arr[:, 2].mean()))
        atomic_write_text(json.dumps(doc), path)
        return doc

    if done < len(seed_list):
        bar = tqdm(total=len(seed_list), initial=done, desc=f"zero-shot {path.stem}", disable=not progress)
        for k, seed in enumerate(seed_list[done:], start=done + 1):
            ep = translator.run(seed)
            rows.append([seed, float(ep.success), float(ep.success_any), float(ep.min_grip_object_distance)])
            bar.update(1)
            if k % flush_every == 0 and k < len(seed_list):
                write(False)
        bar.close()
    elif saved is not None and saved.get("complete"):
        return {k: v for k, v in saved.items() if k not in ("identity", "complete")}
    doc = write(True)
    return {k: v for k, v in doc.items() if k not in ("identity", "complete")}


def collect_demos_resumable(translator: Translator, attempts: int, folder: str | os.PathLike, *, seed: int = 0,
                            identity: dict[str, Any] | None = None, chunk: int = 10,
                            progress: bool = True) -> DemoSet:
    """Run ``attempts`` translated episodes, keep the successful ones, resumable through ``folder``.

    The successful episodes of every ``chunk`` attempts are saved as ``folder/chunk_<k>.pt`` (atomically),
    with a ``progress.json`` of the attempts done; a new call skips the chunks on disk. Every attempt's
    student steps are charged to the returned :class:`~tbc.pipeline.DemoSet`.

    Raises:
        ValueError: On a bad ``attempts`` or ``chunk``, or a folder made with other seeds or another identity.
        RuntimeError: If no attempt succeeds.
    """
    import torch
    from tqdm import tqdm

    for name, v in (("attempts", attempts), ("chunk", chunk)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name} must be a positive int, got {v!r}")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    ident = {"seed": int(seed), "attempts": attempts, "chunk": chunk, **(identity or {})}
    log = folder / "progress.json"
    saved = _load_progress(log, ident)
    chunks: list[dict[str, Any]] = [] if saved is None else saved["rows"]
    n_chunks = -(-attempts // chunk)
    bar = tqdm(total=attempts, initial=sum(c["attempts"] for c in chunks), desc="translated demos",
               disable=not progress)
    for k in range(len(chunks), n_chunks):
        first, last = seed + k * chunk, seed + min(attempts, (k + 1) * chunk)
        kept, steps = [], 0
        for s in range(first, last):
            ep = translator.run(s)
            steps += ep.steps
            if ep.success:
                kept.append(ep.transitions)
            bar.update(1)
        file = folder / f"chunk_{k:05d}.pt"
        if kept:
            tmp = file.with_name(file.name + ".tmp")
            torch.save(torch.cat(kept), tmp)
            os.replace(tmp, file)
        chunks.append({"attempts": last - first, "kept": len(kept), "steps": steps})
        atomic_write_text(json.dumps({"identity": ident, "rows": chunks}), log)
    bar.close()
    parts = [torch.load(folder / f"chunk_{k:05d}.pt", weights_only=False)
             for k, c in enumerate(chunks) if c["kept"]]
    total_steps = sum(c["steps"] for c in chunks)
    if not parts:
        raise RuntimeError(f"0 of {attempts} translated episodes succeeded ({total_steps} student steps spent)")
    return DemoSet(torch.cat(parts), sum(c["kept"] for c in chunks), attempts, total_steps)
