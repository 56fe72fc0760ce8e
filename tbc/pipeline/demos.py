"""Translated demonstrations for TBC: successful tracked student episodes in a HER buffer."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict
from tqdm import tqdm

from tbc.pipeline.transfer import Translator

__all__ = ["DemoSet", "generate_demos", "make_demo_buffer"]


@dataclass
class DemoSet:
    """Demonstrations and what they cost.

    Attributes:
        transitions: Successful student transitions, episodes back to back (``[N]``).
        episodes: Number of demo episodes kept.
        attempts: Translated episodes run.
        student_steps: Student env steps spent on all attempts (they count against TBC's budget).
    """

    transitions: TensorDict
    episodes: int
    attempts: int
    student_steps: int

    @property
    def success_rate(self) -> float:
        """Zero-shot success of the translated episodes."""
        return self.episodes / max(self.attempts, 1)

    def save(self, path) -> None:
        """Save (atomic) with the counts."""
        import os
        import tempfile
        from pathlib import Path

        path = Path(path)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
        os.close(fd)
        torch.save({"transitions": self.transitions.to_dict(), "n": self.transitions.shape[0],
                    "episodes": self.episodes, "attempts": self.attempts, "student_steps": self.student_steps}, tmp)
        os.replace(tmp, path)

    @classmethod
    def load(cls, path) -> DemoSet:
        """Inverse of :meth:`save`."""
        try:
            d = torch.load(path, weights_only=False)
            td = TensorDict(d["transitions"], batch_size=[d["n"]])
        except Exception as err:  # noqa: BLE001 - name the file
            raise ValueError(f"{path}: not a tbc demo file ({err})") from err
        return cls(td, d["episodes"], d["attempts"], d["student_steps"])


def generate_demos(translator: Translator, n_demos: int, *, seed: int = 0, max_attempts: int | None = None,
                   progress: bool = True) -> DemoSet:
    """Run translated episodes (seeds ``seed, seed + 1, ...``) until ``n_demos`` succeed.

    Args:
        translator: The teacher -> student translator.
        n_demos: Successful episodes wanted.
        seed: First episode seed.
        max_attempts: Stop after this many episodes (default ``50 * n_demos``).
        progress: Show a tqdm bar.

    Raises:
        RuntimeError: If no episode succeeds within ``max_attempts``.

    Example:
        >>> import torch
        >>> from tbc.models import PairedAutoencoder
        >>> from tbc.pipeline import build_translator
        >>> from tbc.pipeline.demos import generate_demos
        >>> ae = PairedAutoencoder(28, 28)
        >>> _ = ae.fit_scalers(torch.randn(50, 28), torch.randn(50, 28))
        >>> tr = build_translator("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0", ae)
        >>> generate_demos(tr, 1, max_attempts=1, progress=False)
        Traceback (most recent call last):
        ...
        RuntimeError: 0 of 1 translated episodes succeeded (wanted 1 demos, 50 student steps spent)
    """
    if isinstance(n_demos, bool) or not isinstance(n_demos, int) or n_demos < 1:
        raise ValueError(f"n_demos must be a positive int, got {n_demos!r}")
    limit = max_attempts or 50 * n_demos
    kept, attempts, steps = [], 0, 0
    bar = tqdm(total=n_demos, desc="translated demos", disable=not progress)
    while len(kept) < n_demos and attempts < limit:
        ep = translator.run(seed + attempts)
        attempts += 1
        steps += ep.steps
        if ep.success:
            kept.append(ep.transitions)
            bar.update(1)
    bar.close()
    if len(kept) < n_demos and not kept:
        raise RuntimeError(f"0 of {attempts} translated episodes succeeded (wanted {n_demos} demos, {steps} student steps spent)")
    return DemoSet(torch.cat(kept), len(kept), attempts, steps)


def make_demo_buffer(demos: DemoSet, *, batch_size: int, threshold: float = 0.05, her_ratio: float = 0.8):
    """A HER buffer holding the demos (relabelled at sample time, as the agent's buffer).

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tbc.pipeline.demos import DemoSet, make_demo_buffer
        >>> T = 5
        >>> td = TensorDict({"observation": torch.zeros(T, 2), "desired_goal": torch.zeros(T, 3),
        ...     "achieved_goal": torch.zeros(T, 3), "action": torch.zeros(T, 1),
        ...     "next": {"observation": torch.zeros(T, 2), "desired_goal": torch.zeros(T, 3),
        ...              "achieved_goal": torch.zeros(T, 3), "reward": torch.zeros(T, 1),
        ...              "done": torch.arange(T).eq(T - 1).unsqueeze(-1),
        ...              "terminated": torch.zeros(T, 1, dtype=torch.bool),
        ...              "truncated": torch.arange(T).eq(T - 1).unsqueeze(-1)}}, [T])
        >>> rb = make_demo_buffer(DemoSet(td, 1, 1, T), batch_size=4)
        >>> len(rb)
        5
    """
    from tbc.envs.factory import GoalReward
    from tbc.replay import make_her_buffer

    n = demos.transitions.shape[0]
    rb = make_her_buffer(GoalReward(threshold), max(n, batch_size), batch_size, her_ratio=her_ratio)
    from tbc.training.ddpg import TRANSITION_KEYS

    rb.extend(demos.transitions.select(*TRANSITION_KEYS, strict=False))
    return rb
