"""A transfer recipe: every stage of one teacher -> student transfer, named, frozen and validated.

Example:
    >>> from tbc.recipes import get_recipe
    >>> r = get_recipe("fetch_to_yumiconstrained/push")
    >>> r.teacher, r.student, r.task, r.target_id
    ('Fetch', 'YumiConstrained', 'Push', 'tbc/YumiConstrainedPush-v0')
    >>> r.at_scale(0.01).twins.episodes
    50
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from typing import Any

from tbc.recipes.stages import (
    DemoStage,
    Evidence,
    SharedSpaceStage,
    TrainingStage,
    TranslationStage,
    TwinsStage,
    ZeroShotStage,
    scaled,
)

__all__ = ["Recipe"]

_NAME = re.compile(r"^[a-z]+_to_[a-z]+/[a-z]+$")


@dataclass(frozen=True)
class Recipe:
    """Every stage of one transfer: twins -> shared space -> translation -> zero-shot -> demos -> TBC vs scratch.

    Args:
        name: ``<teacher>_to_<student>/<task>``, the env ids' robot and task names in lower case.
        teacher: Teacher robot name (as in the env ids, e.g. ``"Fetch"``, ``"HandTips"``).
        student: Student robot name (e.g. ``"YumiConstrained"``).
        task: Target task name (e.g. ``"Push"``).
        twins: The proxy-task twin dataset.
        shared_space: Shared-space restarts and their selection.
        translation: The zero-shot translation (also the validation score's and the demos', unless
            ``demos.translation`` says otherwise).
        zero_shot: Held-out zero-shot evaluation.
        demos: Translated demonstrations for TBC.
        training: TBC and its scratch baseline.
        evidence: The figures this recipe was measured to give and where they are recorded.
        summary: One line a user reads in the recipe table.

    Raises:
        ValueError: On a malformed name, a name that does not match the robots and task, or env ids that
            do not exist.

    Example:
        >>> from tbc.recipes import Recipe
        >>> r = Recipe("fetch_to_yumiconstrained/pickandplace", "Fetch", "YumiConstrained", "PickAndPlace")
        >>> r.translation.protocol
        'open-loop'
    """

    name: str
    teacher: str
    student: str
    task: str
    twins: TwinsStage = field(default_factory=TwinsStage)
    shared_space: SharedSpaceStage = field(default_factory=SharedSpaceStage)
    translation: TranslationStage = field(default_factory=TranslationStage)
    zero_shot: ZeroShotStage = field(default_factory=ZeroShotStage)
    demos: DemoStage = field(default_factory=DemoStage)
    training: TrainingStage = field(default_factory=TrainingStage)
    evidence: Evidence = field(default_factory=Evidence)
    summary: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME.match(self.name):
            raise ValueError(f"recipe name must look like '<teacher>_to_<student>/<task>' in lower case, "
                             f"got {self.name!r}")
        expected = f"{self.teacher.lower()}_to_{self.student.lower()}/{self.task.lower()}"
        if self.name != expected:
            raise ValueError(f"recipe name {self.name!r} does not match its robots and task ({expected!r})")
        for name, kind in (("twins", TwinsStage), ("shared_space", SharedSpaceStage),
                           ("translation", TranslationStage), ("zero_shot", ZeroShotStage), ("demos", DemoStage),
                           ("training", TrainingStage), ("evidence", Evidence)):
            if not isinstance(getattr(self, name), kind):
                raise TypeError(f"Recipe.{name} must be a {kind.__name__}, got {type(getattr(self, name)).__name__}")
        from tbc.envs import ENV_IDS

        ids = [self.twins.config(self.teacher, self.student).teacher_id,
               self.twins.config(self.teacher, self.student).student_id, *self.translation.ids(
                   self.teacher, self.student, self.task), *self.demo_translation.ids(self.teacher, self.student,
                                                                                       self.task)]
        missing = sorted({i for i in ids if i not in ENV_IDS})
        if missing:
            raise ValueError(f"recipe {self.name!r} names env ids that do not exist: {missing}")

    @property
    def pair(self) -> str:
        """``<teacher>_to_<student>`` in lower case."""
        return self.name.split("/")[0]

    @property
    def target_id(self) -> str:
        """The student's target-task env id (what TBC and scratch train on)."""
        return f"tbc/{self.student}{self.task}-v0"

    @property
    def demo_translation(self) -> TranslationStage:
        """The translation the demos are collected with."""
        return self.demos.translation or self.translation

    def protocols(self) -> dict[str, TranslationStage]:
        """The zero-shot translations evaluated, by protocol (``"coupled"`` and/or ``"open-loop"``)."""
        out = {self.translation.protocol: self.translation}
        if self.zero_shot.both_protocols and self.translation.protocol == "coupled":
            out["open-loop"] = self.translation.open_loop()
        return out

    def at_scale(self, scale: float) -> Recipe:
        """The same recipe with its counts multiplied by ``scale`` (a quick look; figures are not comparable).

        Scaled: twin episodes, restarts (the ensemble size with them), validation and demo episodes, training
        frames and the evaluation interval. Held-out zero-shot episodes are scaled down to no fewer than 100 (a
        success rate over fewer is no figure). ``scale == 1`` returns the recipe itself.

        Raises:
            ValueError: If ``scale`` is not in ``(0, 1]``.
        """
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not 0 < scale <= 1:
            raise ValueError(f"scale must be in (0, 1], got {scale!r}")
        if scale == 1:
            return self
        s = self.shared_space
        restarts = scaled(s.restarts, scale, 1)
        shared = dataclasses.replace(s, restarts=restarts, ensemble=min(s.ensemble, restarts),
                                     validation_episodes=0 if restarts == 1 else scaled(s.validation_episodes, scale, 10))
        t = self.training
        frames = scaled(t.frames, scale, 1_000)
        training = dataclasses.replace(t, frames=frames, eval_every=max(500, scaled(t.eval_every, scale, 500)),
                                       eval_episodes=scaled(t.eval_episodes, scale, 10),
                                       scratch_frames=None if t.scratch_frames is None
                                       else scaled(t.scratch_frames, scale, 1_000))
        return dataclasses.replace(
            self, twins=dataclasses.replace(self.twins, episodes=scaled(self.twins.episodes, scale, 20)),
            shared_space=shared, zero_shot=dataclasses.replace(self.zero_shot,
                                                               episodes=scaled(self.zero_shot.episodes, scale, 100)),
            demos=dataclasses.replace(self.demos, attempts=scaled(self.demos.attempts, scale, 5)), training=training)

    def describe(self) -> dict[str, Any]:
        """Every stage's settings as one JSON-ready dict (what ``recipe.json`` of a run folder holds)."""
        def plain(v: Any) -> Any:
            if dataclasses.is_dataclass(v):
                return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
            if isinstance(v, dict):
                return {k: plain(x) for k, x in v.items()}
            if isinstance(v, tuple):
                return [plain(x) for x in v]
            return v

        return plain(self)
