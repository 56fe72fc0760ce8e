"""The stages of one transfer recipe: twins, shared space, translation, zero-shot, demos, training.

Each stage is a frozen, validated dataclass that says *what* a stage does (counts, seeds, settings) and
builds the library object that does it (:class:`~tbc.data.TwinConfig`, :class:`~tbc.models.SharedSpaceConfig`,
:class:`~tbc.pipeline.Translator`, :class:`~tbc.training.DDPGConfig`). A :class:`~tbc.recipes.Recipe` chains
them; :func:`~tbc.recipes.run_recipe` runs them.

Example:
    >>> from tbc.recipes.stages import TranslationStage
    >>> t = TranslationStage(anchor=True, hold=True, sync_object=True)
    >>> t.protocol, t.open_loop().protocol
    ('coupled', 'open-loop')
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "DemoStage",
    "Evidence",
    "SharedSpaceStage",
    "TrainingStage",
    "TranslationStage",
    "TwinsStage",
    "ZeroShotStage",
]

# seed ranges of the whole project: tuning/validation, held-out test, fresh re-measurement
VALIDATION_SEED = 8_000_000
HELD_OUT_SEED = 9_000_000
FRESH_SEED = 9_500_000
DEMO_SEED = 3_000_000


def _count(owner: str, name: str, value: Any, minimum: int = 1) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"{owner}.{name} must be an int >= {minimum}, got {value!r}")


def _share(owner: str, name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 1:
        raise ValueError(f"{owner}.{name} must be a share in [0, 1], got {value!r}")


def _freeze(mapping: Mapping[str, Any]) -> dict[str, Any]:
    """A plain dict copy with lists turned into tuples (so two recipes compare equal field by field)."""
    return {k: tuple(v) if isinstance(v, list) else v for k, v in dict(mapping).items()}


def scaled(n: int, scale: float, minimum: int) -> int:
    """``n * scale`` rounded, at least ``minimum`` (and never more than ``n``)."""
    return min(n, max(minimum, int(round(n * scale))))


@dataclass(frozen=True)
class TwinsStage:
    """The proxy-task twin dataset (:func:`tbc.data.generate_twins`).

    Args:
        proxy_task: Task both robots solve from identical starts (the thesis: Pick & Place).
        episodes: Twin pairs kept.
        seed: Dataset seed.
        via_prob: Share of episodes with a via point beside the object (Push recipes).
        touch_prob: Share of episodes that first touch the table (the button recipe).
        chunk_size: Episodes per saved chunk (the unit of resume).

    Example:
        >>> from tbc.recipes.stages import TwinsStage
        >>> TwinsStage(episodes=100, via_prob=0.5).config("Fetch", "YumiConstrained").teacher_id
        'tbc/FetchPickAndPlace-v0'
    """

    proxy_task: str = "PickAndPlace"
    episodes: int = 5000
    seed: int = 0
    via_prob: float = 0.0
    touch_prob: float = 0.0
    chunk_size: int = 50

    def __post_init__(self) -> None:
        _count("TwinsStage", "episodes", self.episodes)
        _count("TwinsStage", "seed", self.seed, 0)
        _count("TwinsStage", "chunk_size", self.chunk_size)
        _share("TwinsStage", "via_prob", self.via_prob)
        _share("TwinsStage", "touch_prob", self.touch_prob)

    def config(self, teacher: str, student: str, *, workers: int = 1):
        """The :class:`~tbc.data.TwinConfig` for two robot names (``workers`` does not change the data)."""
        from tbc.data import TwinConfig

        return TwinConfig(f"tbc/{teacher}{self.proxy_task}-v0", f"tbc/{student}{self.proxy_task}-v0",
                          n_episodes=self.episodes, seed=self.seed, chunk_size=min(self.chunk_size, self.episodes),
                          via_prob=self.via_prob, touch_prob=self.touch_prob, workers=workers)


@dataclass(frozen=True)
class SharedSpaceStage:
    """The shared latent space: independent restarts, scored on validation episodes, the best kept.

    Restart ``r`` trains ``settings`` (one cycle on the linear alignment unless they say otherwise) with seed
    ``seed + r``; each is scored by zero-shot success
    of the recipe's translation on ``validation_episodes`` seeds from ``validation_seed`` (never the held-out
    seeds), and the ``ensemble`` best translate together (their mean decoded state,
    :class:`~tbc.models.PairedAutoencoderEnsemble`; 1: the single best restart).

    Args:
        settings: :class:`~tbc.models.SharedSpaceConfig` fields of every restart (default ``cycles=1``,
            ``realign=False``; ``seed`` comes from this stage).
        restarts: Independent restarts trained.
        ensemble: How many of the best restarts translate together.
        seed: Seed of restart 0.
        validation_seed: First validation episode seed.
        validation_episodes: Validation episodes per restart (0: no scoring, needs ``restarts == 1``).

    Example:
        >>> from tbc.recipes.stages import SharedSpaceStage
        >>> s = SharedSpaceStage({"epochs_per_cycle": 40, "lr": 1e-3}, restarts=2)
        >>> s.config(1).seed, s.config(1).epochs_per_cycle, s.config(1).cycles
        (1, 40, 1)
    """

    settings: Mapping[str, Any] = field(default_factory=dict)
    restarts: int = 1
    ensemble: int = 1
    seed: int = 0
    validation_seed: int = VALIDATION_SEED
    validation_episodes: int = 60

    def __post_init__(self) -> None:
        object.__setattr__(self, "settings", _freeze(self.settings))
        if "seed" in self.settings:
            raise ValueError("SharedSpaceStage.settings must not set 'seed' (restart r is seeded "
                             "SharedSpaceStage.seed + r)")
        self.config(0)  # validates every field by name
        _count("SharedSpaceStage", "restarts", self.restarts)
        _count("SharedSpaceStage", "ensemble", self.ensemble)
        _count("SharedSpaceStage", "seed", self.seed, 0)
        _count("SharedSpaceStage", "validation_seed", self.validation_seed, 0)
        _count("SharedSpaceStage", "validation_episodes", self.validation_episodes, 0)
        if self.ensemble > self.restarts:
            raise ValueError(f"SharedSpaceStage.ensemble ({self.ensemble}) must be <= restarts ({self.restarts})")
        if self.restarts > 1 and self.validation_episodes == 0:
            raise ValueError("SharedSpaceStage with several restarts needs validation_episodes > 0 to choose")

    def config(self, restart: int):
        """The :class:`~tbc.models.SharedSpaceConfig` of restart ``restart``."""
        from tbc.models import SharedSpaceConfig

        return SharedSpaceConfig.from_dict({"cycles": 1, "realign": False, **self.settings,
                                            "seed": self.seed + restart})


# build_translator's options, with the defaults that mean "the thesis' translation"
_TRANSLATOR_OPTIONS = ("gain", "anchor", "hold", "squeeze_below", "parked_at_start", "press_dwell", "press_lift",
                       "blocked_phases", "feedforward", "feedforward_source", "retry", "pusher_gap", "sync_object")


@dataclass(frozen=True)
class TranslationStage:
    """How a teacher episode becomes a student episode (:func:`tbc.pipeline.build_translator`'s options).

    The defaults are the thesis' translation: the decoded student state tracked by a P-controller, the two
    simulators apart. ``retry`` and ``sync_object`` couple the teacher to the student's simulator (the
    *coupled* protocol); without them the teacher runs its own episode (*open-loop*, as in the thesis).

    Args:
        teacher_task: The teacher's own task for the target task (``None``: the target task itself).
        gain: Tracking gain (``None``: the tracker's). The other fields (``anchor``, ``hold``, ``squeeze_below``,
            ``parked_at_start``, ``press_dwell``, ``press_lift``, ``blocked_phases``, ``feedforward``,
            ``feedforward_source``, ``retry``, ``pusher_gap``, ``sync_object``) are the options of
            :func:`tbc.pipeline.build_translator` and :class:`tbc.pipeline.Translator` of the same names.

    Example:
        >>> from tbc.recipes.stages import TranslationStage
        >>> TranslationStage(squeeze_below=0.085).options()["squeeze_below"]
        0.085
    """

    teacher_task: str | None = None
    gain: float | None = None
    anchor: bool = False
    hold: bool = False
    squeeze_below: float | None = None
    parked_at_start: bool = False
    press_dwell: int = 0
    press_lift: float = 0.0
    blocked_phases: tuple[str, ...] = ()
    feedforward: float = 0.0
    feedforward_source: str = "target"
    retry: bool = False
    pusher_gap: float | None = None
    sync_object: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "blocked_phases", tuple(self.blocked_phases))
        for name in ("anchor", "hold", "parked_at_start", "retry", "sync_object"):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"TranslationStage.{name} must be a bool, got {getattr(self, name)!r}")
        for name in ("gain", "squeeze_below", "pusher_gap"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                                  or v <= 0):
                raise ValueError(f"TranslationStage.{name} must be None or a positive number, got {v!r}")
        _count("TranslationStage", "press_dwell", self.press_dwell, 0)
        for name in ("press_lift", "feedforward"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"TranslationStage.{name} must be a non-negative number, got {v!r}")
        if self.feedforward_source not in ("target", "teacher"):
            raise ValueError(f"TranslationStage.feedforward_source must be 'target' or 'teacher', "
                             f"got {self.feedforward_source!r}")

    @property
    def protocol(self) -> str:
        """``"coupled"`` when the teacher sees the student's simulator (retry, sync_object), else ``"open-loop"``."""
        return "coupled" if self.retry or self.sync_object else "open-loop"

    def open_loop(self) -> TranslationStage:
        """The same translation with the teacher running its own episode (no retry, no sync_object)."""
        return dataclasses.replace(self, retry=False, sync_object=False)

    def options(self) -> dict[str, Any]:
        """The keyword arguments of :func:`tbc.pipeline.build_translator`."""
        return {name: getattr(self, name) for name in _TRANSLATOR_OPTIONS}

    def ids(self, teacher: str, student: str, task: str) -> tuple[str, str]:
        """The teacher's and the student's env ids for a target ``task``."""
        return f"tbc/{teacher}{self.teacher_task or task}-v0", f"tbc/{student}{task}-v0"

    def build(self, teacher: str, student: str, task: str, model: Any):
        """The :class:`~tbc.pipeline.Translator` of a model (or ensemble) for a target task."""
        from tbc.pipeline import build_translator

        return build_translator(*self.ids(teacher, student, task), model, **self.options())

    def updated(self, overrides: Mapping[str, Any]) -> TranslationStage:
        """A copy with some fields changed (e.g. from ``--translation KEY=VALUE``), validated.

        Raises:
            ValueError: Naming the keys that are not fields of this stage, or a bad value.

        Example:
            >>> from tbc.recipes.stages import TranslationStage
            >>> TranslationStage().updated({"anchor": True}).anchor
            True
        """
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise ValueError(f"unknown translation options {unknown}; known: {sorted(names)}")
        return dataclasses.replace(self, **overrides)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (what a run folder records of its translation)."""
        d = dataclasses.asdict(self)
        d["blocked_phases"] = list(self.blocked_phases)
        return d


@dataclass(frozen=True)
class ZeroShotStage:
    """Zero-shot evaluation: translated episodes on held-out seeds, success at the last and at any step.

    Args:
        episodes: Held-out episodes per protocol.
        seed: First held-out seed (never used for a choice).
        both_protocols: Also evaluate the open-loop protocol when the recipe's translation is coupled.

    Example:
        >>> from tbc.recipes.stages import ZeroShotStage
        >>> list(ZeroShotStage(episodes=3).seeds())
        [9000000, 9000001, 9000002]
    """

    episodes: int = 300
    seed: int = HELD_OUT_SEED
    both_protocols: bool = True

    def __post_init__(self) -> None:
        _count("ZeroShotStage", "episodes", self.episodes)
        _count("ZeroShotStage", "seed", self.seed, 0)

    def seeds(self) -> range:
        return range(self.seed, self.seed + self.episodes)


@dataclass(frozen=True)
class DemoStage:
    """Translated demonstrations for TBC: a fixed budget of attempts, the successful ones kept.

    Every attempt's student steps are charged to TBC's curve.

    Args:
        attempts: Translated episodes run (seeds ``seed, seed + 1, ...``).
        seed: First demo seed.
        translation: The demos' translation when it differs from the zero-shot one (``None``: the same).

    Example:
        >>> from tbc.recipes.stages import DemoStage
        >>> DemoStage(attempts=200).seed
        3000000
    """

    attempts: int = 200
    seed: int = DEMO_SEED
    translation: TranslationStage | None = None

    def __post_init__(self) -> None:
        _count("DemoStage", "attempts", self.attempts)
        _count("DemoStage", "seed", self.seed, 0)
        if self.translation is not None and not isinstance(self.translation, TranslationStage):
            raise TypeError(f"DemoStage.translation must be a TranslationStage or None, got {self.translation!r}")


@dataclass(frozen=True)
class TrainingStage:
    """TBC (:func:`tbc.pipeline.tbc_config`) and its scratch baseline (:class:`~tbc.training.DDPGConfig`).

    Both train on the student's target task with the same evaluation; scratch gets TBC's online frames plus
    the demos' student steps (or ``scratch_frames``, a longer budget that lets it reach the levels compared),
    and the curves count student steps from zero for scratch and from the demos' steps for TBC.

    Args:
        frames: TBC's online student steps.
        tbc: :func:`~tbc.pipeline.tbc_config` arguments and other ``DDPGConfig`` fields of the TBC run.
        scratch: ``DDPGConfig`` fields of the scratch baseline.
        eval_every: Env steps between evaluations.
        eval_episodes: Evaluation episodes.
        seeds: Training seeds reported.
        scratch_frames: Scratch's budget (``None``: TBC's frames plus the demos' steps).
        stop_at: Stop each run after its first evaluation at or above this success (``None``: train the whole
            budget); steps to every lower level are unaffected.

    Example:
        >>> from tbc.recipes.stages import TrainingStage
        >>> t = TrainingStage(frames=10_000, tbc={"polyak": 0.8}, scratch={"polyak": 0.8})
        >>> cfg = t.tbc_config("tbc/YumiConstrainedPush-v0", seed=0)
        >>> cfg.polyak, cfg.demo_batch_size > 0
        (0.8, True)
    """

    frames: int = 200_000
    tbc: Mapping[str, Any] = field(default_factory=dict)
    scratch: Mapping[str, Any] = field(default_factory=dict)
    eval_every: int = 10_000
    eval_episodes: int = 100
    seeds: tuple[int, ...] = (0, 1, 2)
    scratch_frames: int | None = None
    stop_at: float | None = 0.9

    def __post_init__(self) -> None:
        if self.stop_at is not None:
            _share("TrainingStage", "stop_at", self.stop_at)
        object.__setattr__(self, "tbc", _freeze(self.tbc))
        object.__setattr__(self, "scratch", _freeze(self.scratch))
        object.__setattr__(self, "seeds", tuple(self.seeds))
        _count("TrainingStage", "frames", self.frames)
        _count("TrainingStage", "eval_every", self.eval_every)
        _count("TrainingStage", "eval_episodes", self.eval_episodes)
        if self.scratch_frames is not None:
            _count("TrainingStage", "scratch_frames", self.scratch_frames)
        for owner in ("tbc", "scratch"):
            bad = [k for k in ("env_id", "seed", "total_frames") if k in getattr(self, owner)]
            if bad:
                raise ValueError(f"TrainingStage.{owner} must not set {bad}: the recipe's env, seeds and frames do")
        self.tbc_config("tbc/YumiConstrainedPush-v0", seed=0)  # validates the fields by name
        self.scratch_config("tbc/YumiConstrainedPush-v0", seed=0, demo_steps=0)

    def _common(self) -> dict[str, Any]:
        return {"eval_every": self.eval_every, "eval_episodes": self.eval_episodes,
                "checkpoint_every": self.eval_every}

    def tbc_config(self, env_id: str, *, seed: int):
        """The TBC run's :class:`~tbc.training.DDPGConfig`."""
        from tbc.pipeline import tbc_config

        return tbc_config(env_id, total_frames=self.frames, seed=seed, **{**self._common(), **self.tbc})

    def scratch_config(self, env_id: str, *, seed: int, demo_steps: int):
        """The scratch run's :class:`~tbc.training.DDPGConfig` (``scratch_frames``, or TBC's frames plus the demos'
        steps)."""
        from tbc.training import DDPGConfig

        budget = self.scratch_frames if self.scratch_frames is not None else self.frames + demo_steps
        return DDPGConfig.from_dict({"env_id": env_id, "seed": seed, "total_frames": budget,
                                     **self._common(), **self.scratch})


@dataclass(frozen=True)
class Evidence:
    """What a recipe was measured to do, and where that is recorded.

    Args:
        figures: Measured figures by name (e.g. ``zero_shot_success_last``, ``ratio_steps_to_0.9``).
        seeds: The seeds those figures come from, in words (e.g. ``"300 held-out seeds 9 000 000+"``).
        results: Result files under ``benchmarks/results/`` that hold them.
        note: One line on how the figures were made (and how that differs from the recipe, where it does).

    Example:
        >>> from tbc.recipes.stages import Evidence
        >>> Evidence({"zero_shot_success_last": 0.97}, "300 held-out seeds", ("zs.json",)).figures
        {'zero_shot_success_last': 0.97}
    """

    figures: Mapping[str, float] = field(default_factory=dict)
    seeds: str = ""
    results: tuple[str, ...] = ()
    note: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "figures", dict(self.figures))
        object.__setattr__(self, "results", tuple(self.results))
