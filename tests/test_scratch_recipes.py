from __future__ import annotations

import pytest

from tbc.recipes.scratch import SCRATCH_RECIPES as RECIPES
from tbc.recipes.scratch import ScratchRecipe as Recipe
from tbc.recipes.scratch import scratch_config as recipe
from tbc.training import DDPGConfig


def test_every_recipe_builds_a_valid_config_and_states_its_evidence():
    defaults = DDPGConfig(env_id="tbc/FetchPush-v0")
    for name, r in RECIPES.items():
        cfg = r.config()
        assert cfg.env_id == r.env_id, name
        assert r.evidence and "docs/lab.md" in r.evidence, name
        for key, value in r.settings.items():  # every setting is a real field and differs from the default
            assert getattr(cfg, key) == (tuple(value) if key == "hidden" else value), (name, key)
            assert getattr(defaults, key) != getattr(cfg, key), (name, key)


def test_overrides_win_and_are_validated():
    cfg = recipe("fetch_push", seed=4, hidden=[64, 64])
    assert cfg.seed == 4 and cfg.hidden == (64, 64) and cfg.replay_priority == "goal_motion"
    assert recipe("fetch_push", env_id="tbc/FetchPickAndPlace-v0").env_id == "tbc/FetchPickAndPlace-v0"
    with pytest.raises(ValueError, match="unknown DDPGConfig fields"):
        recipe("fetch_push", batchsize=3)
    with pytest.raises(ValueError, match="unknown scratch recipe .nope.; known"):
        recipe("nope")


def test_her_baselines_is_the_default_config():
    assert recipe("her_baselines").to_dict() == DDPGConfig(env_id="tbc/FetchPush-v0").to_dict()
    assert Recipe("tbc/FetchPush-v0").config().to_dict() == DDPGConfig(env_id="tbc/FetchPush-v0").to_dict()
