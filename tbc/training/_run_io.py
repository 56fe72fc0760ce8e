"""Small run-folder helpers shared by the trainers: atomic text writes, RNG state, the curve PNG."""

from __future__ import annotations

import random
from pathlib import Path
from typing import Any

import numpy as np
import torch

from tbc._io import atomic_write_text

__all__ = ["atomic_write_text", "plot_curve", "rng_state", "same_config", "set_rng_state"]


def rng_state() -> dict[str, Any]:
    """The torch, numpy, python (and CUDA, when in use) RNG states, for checkpoints."""
    state = {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}
    if torch.cuda.is_available() and torch.cuda.is_initialized():  # a learner on CUDA draws from its RNG too
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict[str, Any]) -> None:
    """Restore what :func:`rng_state` returned."""
    torch.set_rng_state(state["torch"].cpu())
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all([s.cpu() for s in state["cuda"]])


def plot_curve(curve: list[list[float]], path: Path, *, title: str) -> None:
    """Success over env steps as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.2))
    if curve:
        x, y = zip(*curve, strict=True)
        ax.plot(x, y, marker=".")
    ax.set_xlabel("env steps")
    ax.set_ylabel("success")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def same_config(config_cls: type, saved: dict[str, Any], cfg: Any, *, extend: bool = False) -> bool:
    """Whether a saved config dict equals ``cfg`` (fields added since it was saved take their defaults).

    With ``extend``, a saved config that differs only by a smaller ``total_frames`` also matches.
    ``config_cls`` is the dataclass (``DDPGConfig``, ``PPOConfig``) with ``from_dict`` and ``to_dict``.
    """
    try:
        old = config_cls.from_dict(saved).to_dict()
    except (TypeError, ValueError):
        return False
    new = cfg.to_dict()
    if extend and old["total_frames"] <= new["total_frames"]:
        old["total_frames"] = new["total_frames"]
    return old == new
