"""TBC training: DDPG + HER + behaviour cloning from translated demonstrations, with TBC's defaults.

:func:`tbc_config` builds the :class:`~tbc.training.DDPGConfig` of a TBC run (a demo batch beside the agent
batch, Q-filtered BC whose weight anneals linearly to zero, critic and BC pre-training on the demos) and
:func:`train_tbc` runs it with a :class:`~tbc.pipeline.DemoSet`, counting the demos' student env steps
on the curve's x axis, so TBC and learning from scratch are compared on the same student budget.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from tbc.pipeline.demos import DemoSet, make_demo_buffer
from tbc.pipeline.transfer import Translator

__all__ = ["collect_translated_demos", "tbc_config", "train_tbc"]

KEEP_RULES = ("success", "moved", "all")

# What keeps a cloned policy online, measured best (session 34, Fetch -> YuMi and Hand -> YuMi Push: the lab log,
# "Push with demos that push with a closed gripper"): a BC floor of 3 with an anchor to the cloned policy, the
# actor frozen for the first 10 k and the normalisers for the first 100 k online steps, demo rows not
# relabelled, faster target networks.
KEEPING_DEFAULTS: dict[str, Any] = {"bc_final": 3.0, "anchor_coef": 1.0, "actor_frozen_frames": 10_000,
                                    "normalizer_frozen_frames": 100_000, "demo_her_ratio": 0.0, "polyak": 0.8,
                                    "fused_adam": True}


def collect_translated_demos(translator: Translator, attempts: int, *, seed: int = 0, keep: str = "success",
                             min_object_move: float = 0.02, progress: bool = True) -> DemoSet:
    """Run ``attempts`` translated episodes and keep the ones that pass ``keep``.

    Unlike :func:`~tbc.pipeline.generate_demos` (run until N successes), the budget here is fixed in
    attempts, so the demos' student-step cost is known in advance.

    Args:
        translator: The teacher -> student translator.
        attempts: Translated episodes to run (seeds ``seed, seed + 1, ...``).
        seed: First episode seed.
        keep: ``"success"`` (success at the last step), ``"moved"`` (the object moved at least
            ``min_object_move``: with HER relabelling such an episode demonstrates reaching the goals it
            did reach, even where it missed the desired one) or ``"all"``.
        min_object_move: Displacement threshold of ``keep="moved"`` [m].
        progress: Show a tqdm bar.

    Returns:
        A :class:`~tbc.pipeline.DemoSet` whose ``student_steps`` counts every attempt.

    Raises:
        ValueError: On a bad ``attempts`` or ``keep``.
        RuntimeError: If no episode passes.

    Example:
        >>> import torch
        >>> from tbc.models import PairedAutoencoder
        >>> from tbc.pipeline import build_translator
        >>> from tbc.pipeline.tbc_training import collect_translated_demos
        >>> ae = PairedAutoencoder(28, 28)
        >>> _ = ae.fit_scalers(torch.randn(50, 28), torch.randn(50, 28))
        >>> tr = build_translator("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0", ae)
        >>> demos = collect_translated_demos(tr, 2, keep="all", progress=False)
        >>> demos.episodes, demos.attempts, demos.student_steps
        (2, 2, 100)
    """
    import torch
    from tqdm import tqdm

    if isinstance(attempts, bool) or not isinstance(attempts, int) or attempts < 1:
        raise ValueError(f"attempts must be a positive int, got {attempts!r}")
    if keep not in KEEP_RULES:
        raise ValueError(f"keep must be one of {KEEP_RULES}, got {keep!r}")
    kept, steps = [], 0
    for k in tqdm(range(attempts), desc=f"translated demos ({keep})", disable=not progress):
        ep = translator.run(seed + k)
        steps += ep.steps
        start = ep.transitions["achieved_goal"][0]
        moved = float((ep.transitions["next", "achieved_goal"] - start).norm(dim=-1).max())
        if keep == "all" or (keep == "success" and ep.success) or (keep == "moved" and moved >= min_object_move):
            kept.append(ep.transitions)
    if not kept:
        raise RuntimeError(f"none of {attempts} translated episodes passed keep={keep!r} ({steps} student steps spent)")
    return DemoSet(torch.cat(kept), len(kept), attempts, steps)


def tbc_config(
    env_id: str,
    *,
    total_frames: int,
    seed: int = 0,
    demo_batch_size: int = 64,
    bc_coef: float = 10.0,
    anneal_fraction: float = 0.4,
    pretrain_updates: int = 3000,
    pretrain_actor: str = "bc",
    q_filter: bool = False,
    **overrides: Any,
):
    """The :class:`~tbc.training.DDPGConfig` of a TBC run.

    The defaults are those of the best measured run (the ``fetch_to_yumiconstrained/push`` recipe's training
    stage; ``docs/lab.md``, *TBC vs DDPG + HER from scratch*): 3 000 updates of plain behaviour cloning while
    the critic pre-trains, then a strong, unfiltered BC term (weight 10) that falls linearly to a floor of 3
    over the first 40 % of the updates, with the policy kept near its clone (:data:`KEEPING_DEFAULTS`: an anchor
    to the cloned policy, the actor and the normalisers frozen at first, polyak 0.8). A Q-filter with a young
    critic undoes the cloning (``benchmarks/bc_pretraining.py``); ``q_filter=True`` turns it on. Before session
    35 the floor and the keeping settings were off by default (``bc_final=0`` and the ``DDPGConfig`` defaults).

    Args:
        env_id: The student's target-task env id.
        total_frames: Student env steps of online training (the demos' steps come on top).
        seed: Run seed.
        demo_batch_size: Demo rows added to every update's agent batch.
        bc_coef: Initial BC weight.
        anneal_fraction: Share of the run's updates over which the BC weight falls linearly to 0 (the thesis
            kept it constant, which biased the policy to the demonstrated states).
        pretrain_updates: Updates on demo batches alone before any interaction.
        pretrain_actor: ``"ddpg_bc"`` (the online loss) or ``"bc"`` (plain behaviour cloning of the demos
            while the critic pre-trains; see :class:`~tbc.training.DDPGConfig`).
        q_filter: Clone a demo action only where the critic prefers it to the policy's.
        **overrides: Any other :class:`~tbc.training.DDPGConfig` field (over :data:`KEEPING_DEFAULTS`).

    Raises:
        ValueError: If ``anneal_fraction`` is not in ``(0, 1]`` or a field is invalid.

    Example:
        >>> from tbc.pipeline.tbc_training import tbc_config
        >>> cfg = tbc_config("tbc/YumiConstrainedPush-v0", total_frames=10_000)
        >>> cfg.bc_schedule, cfg.bc_steps, cfg.demo_batch_size, cfg.pretrain_actor, cfg.q_filter
        ('linear', 1600, 64, 'bc', False)
        >>> cfg.bc_final, cfg.anchor_coef, cfg.polyak
        (3.0, 1.0, 0.8)
    """
    from tbc.training import DDPGConfig

    if isinstance(anneal_fraction, bool) or not isinstance(anneal_fraction, (int, float)) \
            or not 0 < anneal_fraction <= 1:
        raise ValueError(f"anneal_fraction must be in (0, 1], got {anneal_fraction!r}")
    overrides = {**KEEPING_DEFAULTS, **overrides}
    base = DDPGConfig.from_dict({"env_id": env_id, "total_frames": total_frames, "pretrain_updates": pretrain_updates,
                                 **overrides})  # (for the cycle length; the anchor needs the pre-training)
    cycles = max(1, total_frames // (base.episodes_per_cycle * 50))
    bc_steps = max(1, int(anneal_fraction * cycles * base.updates_per_cycle))
    return DDPGConfig.from_dict({
        **base.to_dict(), "seed": seed, "demo_batch_size": demo_batch_size, "bc_coef": bc_coef,
        "bc_final": 0.0, "bc_schedule": "linear", "bc_steps": bc_steps, "pretrain_updates": pretrain_updates,
        "pretrain_actor": pretrain_actor, "q_filter": q_filter, **overrides,
    })


def train_tbc(config, demos: DemoSet, out_dir: str | Path, *, progress: bool = True, extend: bool = False,
              stop_at_success: float | None = None):
    """Train the student with DDPG + HER + BC from ``demos`` (see :func:`tbc_config`).

    Args:
        config: A :class:`~tbc.training.DDPGConfig` with ``demo_batch_size > 0`` (e.g. from
            :func:`tbc_config`).
        demos: The translated demonstrations; their ``student_steps`` start the curve's x axis.
        out_dir: Run folder (resumable, see :func:`~tbc.training.train_ddpg`).
        progress: Show a progress bar.
        extend: Train a finished run further (see :func:`~tbc.training.train_ddpg`).
        stop_at_success: Stop after the first evaluation at or above this success (see
            :func:`~tbc.training.train_ddpg`).

    Returns:
        The :class:`~tbc.training.TrainResult`.

    Raises:
        ValueError: If the config has no demo batch.

    Example:
        >>> import tempfile, torch
        >>> from tbc.models import PairedAutoencoder
        >>> from tbc.pipeline import build_translator, generate_demos
        >>> from tbc.pipeline.tbc_training import tbc_config, train_tbc
        >>> ae = PairedAutoencoder(28, 28)
        >>> _ = ae.fit_scalers(torch.randn(50, 28), torch.randn(50, 28))
        >>> tr = build_translator("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlace-v0", ae)
        >>> demos = generate_demos(tr, 1, max_attempts=200, progress=False)  # doctest: +SKIP
        >>> cfg = tbc_config("tbc/FetchPickAndPlace-v0", total_frames=200, eval_every=100, eval_episodes=2)
        >>> cfg.pretrain_updates
        3000
    """
    from tbc.envs import reward_fn
    from tbc.training import train_ddpg

    if config.demo_batch_size < 1:
        raise ValueError(f"a TBC run needs DDPGConfig.demo_batch_size > 0, got {config.demo_batch_size}")
    her_ratio = config.her_ratio if config.demo_her_ratio is None else config.demo_her_ratio
    if config.reward_threshold is None:
        buffer = make_demo_buffer(demos, batch_size=config.demo_batch_size, her_ratio=her_ratio,
                                  threshold=reward_fn(config.env_id, **config.make_kwargs).threshold)
    else:  # the demos were recorded with the env's radius: their stored rewards follow the training one
        buffer = make_demo_buffer(demos, batch_size=config.demo_batch_size, her_ratio=her_ratio,
                                  threshold=config.reward_threshold, recompute_rewards=True)
    return train_ddpg(config, out_dir, demo_buffer=buffer, demo_frames=demos.student_steps,
                      progress=progress, extend=extend,
                      stop_at_success=stop_at_success)
