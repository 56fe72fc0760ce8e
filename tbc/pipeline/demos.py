"""Translated demonstrations for TBC: successful tracked student episodes in a HER buffer."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
from tensordict import TensorDict
from tqdm import tqdm

from tbc._version import __version__
from tbc.models.safe_io import atomic_save, digest
from tbc.pipeline.transfer import Translator

__all__ = ["DemoSet", "generate_demos", "make_demo_buffer"]

DEMO_FORMAT = "tbc.DemoSet"
DEMO_FORMAT_VERSION = 1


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

    def save(self, path: str | Path) -> Path:
        """Save atomically (temp file + rename; an existing file survives a failed save), with the counts.

        The file records a format tag, its version, the tbc version and a SHA-256 of its content, which
        :meth:`load` checks.

        Example:
            >>> import os, tempfile, torch
            >>> from tensordict import TensorDict
            >>> from tbc.pipeline import DemoSet
            >>> demos = DemoSet(TensorDict({"action": torch.zeros(3, 2)}, [3]), 1, 2, 100)
            >>> with tempfile.TemporaryDirectory() as d:
            ...     back = DemoSet.load(demos.save(os.path.join(d, "demos.pt")))
            >>> back.episodes, back.attempts, back.student_steps, back.transitions.shape
            (1, 2, 100, torch.Size([3]))
        """
        body = {"transitions": self.transitions.to_dict(), "n": int(self.transitions.shape[0]),
                "episodes": int(self.episodes), "attempts": int(self.attempts),
                "student_steps": int(self.student_steps)}
        payload = {"format": DEMO_FORMAT, "format_version": DEMO_FORMAT_VERSION, "tbc_version": __version__,
                   **body, "sha256": digest(body)}
        return atomic_save(payload, path)

    @classmethod
    def load(cls, path: str | Path) -> DemoSet:
        """Inverse of :meth:`save`; every error names the file and what is wrong.

        Raises:
            FileNotFoundError: If ``path`` does not exist.
            ValueError: If the file is truncated or corrupt (unreadable or failing its checksum), not a tbc
                demo file, of a newer format version, or inconsistent (missing fields, wrong sizes).

        Example:
            >>> from tbc.pipeline import DemoSet
            >>> DemoSet.load("/no/such/demos.pt")
            Traceback (most recent call last):
            ...
            FileNotFoundError: /no/such/demos.pt: no such demo file
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such demo file")
        try:
            d = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as err:  # noqa: BLE001 - truncated zip, random bytes, pickle errors ...
            raise ValueError(f"{path}: cannot read the demo file (truncated or corrupt?): "
                             f"{type(err).__name__}: {err}") from err
        if not isinstance(d, dict):
            raise ValueError(f"{path}: not a tbc demo file (holds a {type(d).__name__})")
        fmt = d.get("format", DEMO_FORMAT if "transitions" in d else None)  # files of tbc 0.1.0 had no tag
        if fmt != DEMO_FORMAT:
            raise ValueError(f"{path}: not a tbc demo file (format {fmt!r}, expected {DEMO_FORMAT!r})")
        version = d.get("format_version", 0)
        if not isinstance(version, int) or version > DEMO_FORMAT_VERSION:
            raise ValueError(f"{path}: demo file format version {version!r} is not supported (this tbc "
                             f"{__version__} reads <= {DEMO_FORMAT_VERSION}); written by tbc {d.get('tbc_version')!r}")
        missing = sorted({"transitions", "n", "episodes", "attempts", "student_steps"} - set(d))
        if missing:
            raise ValueError(f"{path}: inconsistent demo file: missing {missing}")
        body = {k: d[k] for k in ("transitions", "n", "episodes", "attempts", "student_steps")}
        if "sha256" in d:
            try:
                actual = digest(body)
            except TypeError as err:
                raise ValueError(f"{path}: inconsistent demo file: {err}") from err
            if actual != d["sha256"]:
                raise ValueError(f"{path}: checksum mismatch: the demos differ from what was written (corrupt file)")
        try:
            td = TensorDict(d["transitions"], batch_size=[d["n"]])
        except Exception as err:  # noqa: BLE001 - name the file
            raise ValueError(f"{path}: inconsistent demo file: {type(err).__name__}: {err}") from err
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


def make_demo_buffer(demos: DemoSet, *, batch_size: int, threshold: float = 0.05, her_ratio: float = 0.8,
                     recompute_rewards: bool = False):
    """A HER buffer holding the demos (relabelled at sample time, as the agent's buffer).

    Args:
        demos: The demonstrations.
        batch_size: The buffer's default sample size.
        threshold: Success radius (m) of the relabelling reward.
        her_ratio: Share of relabelled samples.
        recompute_rewards: Replace the stored ``("next", "reward")`` by the sparse reward at ``threshold``
            (the demos were recorded with the env's radius; a run that trains on another radius, see
            ``DDPGConfig.reward_threshold``, needs its un-relabelled rows to agree). The demos are not modified.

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

    rows = demos.transitions.select(*TRANSITION_KEYS, strict=False)
    if recompute_rewards:
        rows = rows.clone()
        rows.set(("next", "reward"), GoalReward(threshold)(rows).to(rows.get(("next", "reward")).dtype))
    rb.extend(rows)
    return rb
