"""Recipes: what tbc measured best, as named, frozen descriptions that run end to end.

A transfer recipe (:class:`Recipe`, named ``<teacher>_to_<student>/<task>``) describes every stage of one
transfer — twins, shared space and the rule that picks among its restarts, translation, zero-shot
evaluation, demos, TBC training and its scratch baseline — and carries the figures it was measured to give.
:func:`run_recipe` runs one in a folder, resumably; ``examples/transfer.py`` is its command line. The scratch
recipes (:data:`SCRATCH_RECIPES`) are the DDPG + HER presets per task.

Example:
    >>> from tbc.recipes import RECIPES, get_recipe
    >>> r = get_recipe("fetch_to_yumiconstrained/push")
    >>> r.translation.protocol, r.evidence.figures["zero_shot_success_last"]
    ('coupled', 0.973)
"""

from tbc.recipes.catalog import RECIPES, get_recipe
from tbc.recipes.recipe import Recipe
from tbc.recipes.runner import STAGES, run_recipe, summary_table
from tbc.recipes.scratch import SCRATCH_RECIPES, ScratchRecipe, scratch_config
from tbc.recipes.stages import (
    DemoStage,
    Evidence,
    SharedSpaceStage,
    TrainingStage,
    TranslationStage,
    TwinsStage,
    ZeroShotStage,
)

__all__ = [
    "RECIPES",
    "SCRATCH_RECIPES",
    "STAGES",
    "DemoStage",
    "Evidence",
    "Recipe",
    "ScratchRecipe",
    "SharedSpaceStage",
    "TrainingStage",
    "TranslationStage",
    "TwinsStage",
    "ZeroShotStage",
    "get_recipe",
    "run_recipe",
    "scratch_config",
    "summary_table",
]
