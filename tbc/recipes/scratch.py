"""Scratch recipes: the DDPG + HER settings that measured best on each task, as :class:`DDPGConfig` presets.

A recipe is a small dict of :class:`~tbc.training.DDPGConfig` fields on top of the defaults (the 2018 HER
baselines). Each entry states the figure it was chosen by and where it is recorded (``docs/lab.md``,
``benchmarks/results/*.json``); a recipe is only added with such a figure. The transfer recipes
(:mod:`tbc.recipes.catalog`) name their scratch baselines from these.

Example:
    >>> from tbc.recipes.scratch import SCRATCH_RECIPES, scratch_config
    >>> sorted(SCRATCH_RECIPES)
    ['fetch_pick_and_place', 'fetch_push', 'fetch_push_fast', 'her_baselines', 'yumi_push']
    >>> cfg = scratch_config("fetch_push", seed=3, total_frames=200_000)
    >>> cfg.hidden, cfg.replay_priority, cfg.reward_threshold, cfg.seed
    ((256, 256), 'goal_motion', 0.03, 3)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from tbc.training.config import DDPGConfig

__all__ = ["SCRATCH_RECIPES", "ScratchRecipe", "scratch_config"]


@dataclass(frozen=True)
class ScratchRecipe:
    """A named set of :class:`DDPGConfig` overrides with the env it was measured on.

    Args:
        env_id: Env the recipe was measured on (its default ``env_id``; another env may be given).
        settings: ``DDPGConfig`` fields that differ from the defaults.
        evidence: One line: the measured figure and the ``docs/lab.md`` section that holds it.
        curves: Where its learning curves are: ``"<results file>:<curve label>"`` (the label without
            ``/seed<k>``), read by the results page.

    Example:
        >>> from tbc.recipes.scratch import ScratchRecipe
        >>> r = ScratchRecipe("tbc/FetchPush-v0", {"polyak": 0.8}, "an example, not measured")
        >>> r.config(seed=1).polyak
        0.8
    """

    env_id: str
    settings: dict[str, Any] = field(default_factory=dict)
    evidence: str = ""
    curves: str = ""

    def config(self, **overrides: Any) -> DDPGConfig:
        """The :class:`DDPGConfig` of this recipe, with ``overrides`` applied last (validated)."""
        return DDPGConfig.from_dict({"env_id": self.env_id, **self.settings, **overrides})


# the fetch_push settings, which fetch_push_fast builds on
_FETCH_PUSH: dict[str, Any] = {"replay_priority": "goal_motion", "hidden": (256, 256), "fused_adam": True,
                               "reward_threshold": 0.03}

SCRATCH_RECIPES: dict[str, ScratchRecipe] = {
    "her_baselines": ScratchRecipe(
        "tbc/FetchPush-v0", {},
        "the defaults (2018 HER baselines, one worker); FetchPush median 0.13 at 200 k, seeds 0-2 "
        "(docs/lab.md, 'DDPG + HER from scratch')",
        curves="scratch.json:scratch/tbc/FetchPush-v0"),
    "fetch_push": ScratchRecipe(
        "tbc/FetchPush-v0",
        _FETCH_PUSH,
        "FetchPush steps to 0.9 120 k / 140 k / 120 k (seeds 0-2) and 140 k / 200 k / 140 k (seeds 3-5) with the "
        "3 cm training radius (docs/lab.md, 'FetchPush with a 3 cm training radius'), against 160 k / 160 k / "
        "not within 200 k and 200 k / not within 200 k / 180 k without it ('FetchPush with goal-motion replay "
        "and smaller networks')",
        curves="scratch.json:scratch_motion_h2x256_thr03/tbc/FetchPush-v0"),
    "fetch_push_fast": ScratchRecipe(
        "tbc/FetchPush-v0",
        {**_FETCH_PUSH, "collector": "multiasync", "policy_delay": 2},
        "the fetch_push recipe with collection overlapped in a second process and TD3's delayed actor: FetchPush "
        "steps to 0.9 160 k / 120 k / 160 k (seeds 0-2) and 160 k / 160 k / 200 k (seeds 3-5); 4.01 min / 100 k (3.72-4.31) "
        "against 6.06 for fetch_push, timed alone on a 2-vCPU Zen 5 VM, and 6.29 against 10.86 on a Zen 4 VM "
        "(docs/lab.md, 'FetchPush with the 3 cm radius, overlapped collection and the delayed actor' and 'The fast "
        "setting with 32 updates per cycle'); faster per minute, slower per env step",
        curves="scratch.json:scratch_motion_h2x256_thr03_delay2_async/tbc/FetchPush-v0"),
    "fetch_pick_and_place": ScratchRecipe(
        "tbc/FetchPickAndPlace-v0",
        {"replay_priority": "goal_motion", "hidden": (256, 256), "fused_adam": True,
         "random_eps": 0.08, "random_repeat": 5},
        "FetchPickAndPlace steps to 0.9: 380 k / 400 k / 460 k / 500 k / 420 k on seeds 0-4, against 520 k / not "
        "within 600 k / not within 600 k for seeds 0-2 without held random actions (docs/lab.md, "
        "'FetchPickAndPlace with each random action held for 5 steps'); the FetchPush recipe plus random "
        "actions held for 5 steps, which were slower on FetchPush",
        curves="scratch.json:scratch_motion_h2x256_rep5/tbc/FetchPickAndPlace-v0"),
    "yumi_push": ScratchRecipe(
        "tbc/YumiConstrainedPush-v0", {"polyak": 0.8, "fused_adam": True, "reward_threshold": 0.03},
        "YumiConstrainedPush steps to 0.9 100 k / 90 k / 100 k on seeds 0-2 with the 3 cm training radius, "
        "against 120 k / 130 k / 120 k without it (docs/lab.md, 'A tighter success radius for the training "
        "reward'); polyak 0.8 from 'Faster target networks'; goal-motion replay was slower there (150 k)",
        curves="tbc.json:scratch_pol80_thr03/tbc/YumiConstrainedPush-v0"),
}


def scratch_config(name: str, **overrides: Any) -> DDPGConfig:
    """The :class:`DDPGConfig` of the recipe ``name``, with ``overrides`` (any ``DDPGConfig`` field) applied.

    Raises:
        ValueError: ``name`` is not in :data:`SCRATCH_RECIPES` (the message lists them), or an override is not a
            ``DDPGConfig`` field.

    Example:
        >>> from tbc.recipes.scratch import scratch_config
        >>> scratch_config("yumi_push").polyak
        0.8
        >>> scratch_config("fetch_pull")
        Traceback (most recent call last):
        ...
        ValueError: unknown scratch recipe 'fetch_pull'; known: ['fetch_pick_and_place', 'fetch_push', 'fetch_push_fast', 'her_baselines', 'yumi_push']
    """
    if name not in SCRATCH_RECIPES:
        raise ValueError(f"unknown scratch recipe {name!r}; known: {sorted(SCRATCH_RECIPES)}")
    return SCRATCH_RECIPES[name].config(**overrides)
