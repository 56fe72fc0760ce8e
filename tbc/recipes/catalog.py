"""The transfer recipes: what tbc measured best for each teacher -> student transfer, one source of truth.

Every figure in a recipe's :class:`~tbc.recipes.stages.Evidence` is the one recorded in the named result files
(``benchmarks/results/``); the history of how each setting was chosen is in the lab log of the docs. Where a
recipe's stage was never measured as written (a training stage carried over from another task), its evidence
says so.

Example:
    >>> from tbc.recipes import RECIPES
    >>> sorted(RECIPES)[:2]
    ['fetch_to_yumiconstrained/pickandplace', 'fetch_to_yumiconstrained/pickandplacebutton']
"""

from __future__ import annotations

import dataclasses

from tbc.recipes.recipe import Recipe
from tbc.recipes.stages import (
    DemoStage,
    Evidence,
    SharedSpaceStage,
    TrainingStage,
    TranslationStage,
    TwinsStage,
    ZeroShotStage,
)

__all__ = ["RECIPES", "get_recipe"]

# The TBC training stage that met issue #9's Push bar (session 34): BC pre-training (3 000 plain-BC updates),
# a BC weight of 10 falling to a floor of 3 over 40 % of the updates, an anchor to the cloned policy, the actor
# frozen for 10 k and the normalisers for 100 k online steps, demo rows not relabelled, polyak 0.8.
_FLOOR3 = {"anneal_fraction": 0.4, "pretrain_actor": "bc", "pretrain_updates": 3000, "q_filter": False,
           "bc_coef": 10.0, "bc_final": 3.0, "anchor_coef": 1.0, "actor_frozen_frames": 10_000,
           "normalizer_frozen_frames": 100_000, "demo_her_ratio": 0.0, "polyak": 0.8, "fused_adam": True}
# its scratch baseline (`scratch_pol80`: polyak 0.8, the env's 5 cm reward, as TBC's)
_SCRATCH = {"polyak": 0.8, "fused_adam": True}
# scratch's budget is longer than TBC's (200 k, as measured): it reaches 0.9 at 120-170 k
_PUSH_TRAINING = TrainingStage(frames=100_000, tbc=_FLOOR3, scratch=_SCRATCH, scratch_frames=200_000, eval_every=10_000,
                               eval_episodes=100)

# Fetch -> YuMi-constrained Push (session 32): via-point twins, offset-weighted cross-reconstruction model,
# object-anchored held translation with the teacher's motion fed forward, the teacher coupled (retry, sync_object)
_PUSH_SPACE = SharedSpaceStage({"epochs_per_cycle": 40, "lr": 1e-3, "lambda_cross": 1.0, "offset_weight": 5.0},
                               restarts=2, ensemble=1, seed=1, validation_episodes=240)
_PUSH_TRANSLATION = TranslationStage(anchor=True, hold=True, gain=0.3, feedforward=1.0, feedforward_source="teacher",
                                     pusher_gap=0.18, retry=True, sync_object=True)

_FETCH_PUSH = Recipe(
    "fetch_to_yumiconstrained/push", "Fetch", "YumiConstrained", "Push",
    twins=TwinsStage(episodes=5000, seed=0, via_prob=0.5),
    shared_space=_PUSH_SPACE,
    translation=_PUSH_TRANSLATION,
    zero_shot=ZeroShotStage(episodes=300),
    # demos push with a closed gripper (no pusher gap): they clone into a policy that goes on learning
    demos=DemoStage(attempts=200, translation=dataclasses.replace(_PUSH_TRANSLATION, pusher_gap=None)),
    training=_PUSH_TRAINING,
    evidence=Evidence(
        {"zero_shot_success_last": 0.973, "zero_shot_success_any": 0.983, "zero_shot_open_loop_success_last": 0.893,
         "demos_kept": 146, "demo_attempts": 200, "steps_to_0.9/tbc/median": 60_000,
         "steps_to_0.9/scratch/median": 135_000, "ratio_steps_to_0.9": 0.444},
        "zero-shot: 300 held-out seeds 9 000 000+ (coupled: retry + sync_object; open-loop figure: retry only, "
        "the session-32 selected restart); training: seeds 0-5",
        ("zs_failures_ow5_s1r0_s32_push_heldout_pg18_retry_sync.json", "restarts_push_ow5_s1_pg18_retry_s32.json",
         "tbc.json"),
        "TBC kind tbc_ow5s1r0s32_retry_sync_dher0_frozen_anchor1_bcf3_pol80 against scratch_pol80 (ratio 0.417 on "
        "seeds 0-2, 0.56 on 3-5); the restarts were validated with retry but without sync_object, here with both"),
    summary="Fetch pushes a box, YuMi (4-D) learns to: the headline transfer")

_FETCH_PUSH_SPHERE = dataclasses.replace(
    _FETCH_PUSH, name="fetch_to_yumiconstrained/pushsphere", task="PushSphere",
    evidence=Evidence(
        {"zero_shot_success_last": 0.703, "zero_shot_success_any": 0.773, "zero_shot_open_loop_success_last": 0.327,
         "demos_kept": 144, "demo_attempts": 200},
        "300 held-out seeds 9 000 000+ (coupled; open-loop: no retry, no sync_object)",
        ("recipes.json", "zs_failures_ow5_s1r1_pushsphere_heldout_pg18_retry_sync.json"),
        "this recipe run end to end (session 35): restart 0 chosen on sphere validation (0.725 against 0.358); the "
        "box-validated restart 1 of session 29 gave 0.420. TBC with this training stage not yet measured on the "
        "sphere: the earlier via_bc recipe reached 0.9 in 0.60x scratch's steps (tbc.json, tbc_via_bc)"),
    summary="Fetch pushes a sphere, YuMi learns to (the box recipe on a rolling object)")

# Pick & Place (session 9): plain twins, one 40-epoch cycle, the tracker squeezes a decoded grasp; open-loop
_PNP_TRANSLATION = TranslationStage(squeeze_below=0.085)
_FETCH_PNP = Recipe(
    "fetch_to_yumiconstrained/pickandplace", "Fetch", "YumiConstrained", "PickAndPlace",
    twins=TwinsStage(episodes=5000, seed=0),
    shared_space=SharedSpaceStage({"epochs_per_cycle": 40, "lr": 1e-3}, restarts=1, seed=0, validation_episodes=0),
    translation=_PNP_TRANSLATION,
    zero_shot=ZeroShotStage(episodes=300),
    demos=DemoStage(attempts=100),
    training=dataclasses.replace(_PUSH_TRAINING, frames=150_000),
    evidence=Evidence(
        {"zero_shot_success_last": 0.987, "zero_shot_success_any": 1.0},
        "300 held-out seeds 9 000 000+ (open-loop)",
        ("zero_shot_squeeze.json",),
        "restart 0 of the plain model (restarts 1-2: 0.957 / 0.953); TBC with this training stage not yet measured "
        "on Pick & Place (an earlier recipe reached 0.9 at 135 k / 115 k while scratch was at 0.45 after 150 k)"),
    summary="Fetch picks and places a box, YuMi (4-D) learns to (the proxy task itself)")

_FETCH_PNP_SPHERE = dataclasses.replace(
    _FETCH_PNP, name="fetch_to_yumiconstrained/pickandplacesphere", task="PickAndPlaceSphere",
    evidence=Evidence(
        {"zero_shot_success_last": 0.693, "zero_shot_success_any": 0.783},
        "300 held-out seeds 9 000 000+ (open-loop)",
        ("zero_shot_squeeze.json",),
        "the box Pick & Place model and translation on the sphere; no TBC run yet"),
    summary="Fetch picks and places a sphere, YuMi learns to (the box recipe on a rolling object)")

# Pick & Place with a button (session 12): touch twins, three DTW cycles, the press translated
_BUTTON_TRANSLATION = TranslationStage(anchor=True, hold=True, squeeze_below=0.1, parked_at_start=True, press_dwell=6,
                                       press_lift=0.1, blocked_phases=("press",))
_FETCH_BUTTON = Recipe(
    "fetch_to_yumiconstrained/pickandplacebutton", "Fetch", "YumiConstrained", "PickAndPlaceButton",
    twins=TwinsStage(episodes=5000, seed=0, touch_prob=0.3),
    shared_space=SharedSpaceStage({"cycles": 3, "realign": True, "epochs_per_cycle": 40, "lr": 1e-3}, restarts=1,
                                  seed=0, validation_episodes=0),
    translation=_BUTTON_TRANSLATION,
    zero_shot=ZeroShotStage(episodes=300),
    demos=DemoStage(attempts=200),
    training=TrainingStage(
        frames=200_000, scratch=_SCRATCH, eval_every=10_000, eval_episodes=100,
        tbc={"polyak": 0.8, "fused_adam": True, "bc_final": 1.0, "anchor_coef": 1.0, "actor_frozen_frames": 20_000,
             "normalizer_frozen_frames": 100_000, "demo_her_ratio": None}),
    evidence=Evidence(
        {"zero_shot_success_last": 0.843, "zero_shot_success_any": 0.93, "demos_kept": 167, "demo_attempts": 200,
         "steps_to_0.9/tbc/median": 196_000},
        "zero-shot: 300 held-out seeds 9 000 000+ (open-loop); training: seeds 0-2",
        ("zero_shot_button_touch.json", "tbc.json"),
        "TBC kind tbc_touch_lift_frozen_anchor1_bcf1_pol80, whose BC schedule was set by a 60 k budget and then "
        "extended to 200 k (here: one 200 k schedule); scratch_pol80 reached 0.07-0.12 within its 126 k budget, "
        "so no ratio exists"),
    summary="Fetch presses a button, then picks and places; YuMi learns both")

# Shadow Hand (fingertip-observed) -> YuMi Push (session 33): ensemble of the best restarts, feed-forward, hold, retry
_HAND_TRANSLATION = TranslationStage(anchor=True, hold=True, gain=0.3, feedforward=1.0, feedforward_source="teacher",
                                     retry=True)
_HAND_PUSH = Recipe(
    "handtips_to_yumiconstrained/push", "HandTips", "YumiConstrained", "Push",
    twins=TwinsStage(episodes=5000, seed=0),
    shared_space=SharedSpaceStage({"epochs_per_cycle": 16, "lr": 1e-3, "lambda_cross": 1.0}, restarts=8, ensemble=3,
                                  seed=0, validation_episodes=240),
    translation=_HAND_TRANSLATION,
    zero_shot=ZeroShotStage(episodes=300),
    demos=DemoStage(attempts=200),
    training=_PUSH_TRAINING,
    evidence=Evidence(
        {"zero_shot_success_last": 0.643, "demos_kept": 128, "demo_attempts": 200, "steps_to_0.9/tbc/median": 70_000,
         "steps_to_0.9/scratch/median": 120_000, "ratio_steps_to_0.9": 0.583},
        "zero-shot: 300 held-out seeds 9 000 000+ (coupled: retry); training: seeds 0-2",
        ("zs_failures_handtips5000_ens3_push_heldout_hold_retry_ff1t_g03.json", "tbc.json"),
        "the measured ensemble took the 3 best by validation of 20 restarts run in several batches (seeds 0-2, 16 "
        "and 40 epochs); the recipe runs 8 restarts of one setting; TBC kind "
        "tbc_handtips_ens3_dher0_frozen_anchor1_bcf3_pol80 against scratch_pol80"),
    summary="the Shadow Hand pushes a box with its fingertips, YuMi learns to")

RECIPES: dict[str, Recipe] = {r.name: r for r in (_FETCH_PUSH, _FETCH_PUSH_SPHERE, _FETCH_PNP, _FETCH_PNP_SPHERE,
                                                    _FETCH_BUTTON, _HAND_PUSH)}


def get_recipe(name: str) -> Recipe:
    """The transfer recipe ``name`` (``<teacher>_to_<student>/<task>``).

    Raises:
        ValueError: If there is no such recipe (the message lists them).

    Example:
        >>> from tbc.recipes import get_recipe
        >>> get_recipe("fetch_to_yumiconstrained/push").translation.sync_object
        True
        >>> get_recipe("fetch_to_yumi/push")
        Traceback (most recent call last):
        ...
        ValueError: unknown recipe 'fetch_to_yumi/push'; known: ['fetch_to_yumiconstrained/pickandplace', ...]
    """
    if name not in RECIPES:
        raise ValueError(f"unknown recipe {name!r}; known: {sorted(RECIPES)}")
    return RECIPES[name]
