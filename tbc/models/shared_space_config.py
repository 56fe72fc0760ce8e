"""The hyper-parameters of shared-space training (:func:`tbc.models.train_shared_space`), validated.

Example:
    >>> from tbc.models import SharedSpaceConfig
    >>> cfg = SharedSpaceConfig(cycles=2, lambda_cross=1.0)
    >>> cfg.cycles, cfg.hidden, cfg.latent_dim
    (2, (60, 60), 15)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

from tbc.models.paired_autoencoder import ACTIVATIONS

__all__ = ["SharedSpaceConfig"]


@dataclass
class SharedSpaceConfig:
    """Hyper-parameters of :func:`train_shared_space`.

    The defaults are the best measured training schedule, the one every box recipe uses (:mod:`tbc.recipes`): one
    40-epoch cycle at lr 1e-3 (the 2019 schedule, 12 DTW cycles of 80 epochs at lr 1e-4, is
    :meth:`thesis`; 80 epochs instead of 40 measured 0.547 against 0.587 zero-shot Pick & Place, and DTW
    cycles 0.217 on Push: the lab log). The loss terms default to the thesis' (no cross-reconstruction, no
    offset weight).

    Attributes:
        cycles: Training cycles (train, evaluate, realign).
        epochs_per_cycle: Epochs over all aligned training pairs per cycle.
        batch_size: Pairs per Adam step.
        lr: Adam learning rate.
        lambda_sim: Weight of the latent similarity loss.
        lambda_cross: Weight of the cross-reconstruction loss (each decoder fed the other robot's code of the
            aligned pair; see :mod:`tbc.models.paired_autoencoder`). 0, the thesis' loss, by default.
        offset_weight: Weight of each robot's object-offset features (``object position - grasp point``,
            what an object-anchored translation decodes) in every training reconstruction term of that
            robot (validation losses stay unweighted). 1, the thesis' loss, by default; other values need
            the slices (``offset_slices`` of :func:`train_shared_space`; :func:`tbc.pipeline.fit_shared_space`
            passes the robots' own).
        val_fraction: Fraction of episodes held out for validation (at least one episode).
        reinit_each_cycle: Re-initialise parameters (and Adam) at the start of every cycle; if false
            training continues from the previous cycle's weights.
        realign: Realign the training pairs by DTW in the latent space after each cycle. If false every
            cycle trains on the linear alignment, so with ``reinit_each_cycle`` the cycles are independent
            restarts (other initialisation and batch order) among which the best is selected.
        initial_alignment: The pairs of the first cycle (and of every cycle without ``realign``):
            ``"linear"`` (linear time alignment) or ``"phases"`` (the ``initial_paths`` given to
            :func:`train_shared_space`, e.g. :func:`tbc.alignment.phase_path` of the twin teachers' phases;
            :func:`tbc.pipeline.fit_shared_space` computes them).
        dtw_band: Sakoe-Chiba half-width for the realignment (``None``: exact, unconstrained DTW).
        dtw_parallel: Run the DTW over numba's threads.
        hidden: Encoder hidden widths (decoder mirrored).
        latent_dim: Size of the shared latent code.
        activation: Hidden activation name (see :data:`tbc.models.ACTIVATIONS`).
        std_floor: Standardiser std floor.
        seed: Seed of the split, the initialisations and the batch order.

    Example:
        >>> from tbc.models import SharedSpaceConfig
        >>> SharedSpaceConfig(cycles=3).epochs_per_cycle
        40
        >>> SharedSpaceConfig.thesis().cycles, SharedSpaceConfig.thesis().lr
        (12, 0.0001)
    """

    cycles: int = 1
    epochs_per_cycle: int = 40
    batch_size: int = 128
    lr: float = 1e-3
    lambda_sim: float = 2.0
    lambda_cross: float = 0.0
    offset_weight: float = 1.0
    val_fraction: float = 0.2
    reinit_each_cycle: bool = True
    realign: bool = True
    initial_alignment: str = "linear"
    dtw_band: int | None = None
    dtw_parallel: bool = False
    hidden: tuple[int, ...] = (60, 60)
    latent_dim: int = 15
    activation: str = "relu"
    std_floor: float = 1e-2
    seed: int = 0

    def __post_init__(self) -> None:
        def bad(name: str, expected: str) -> ValueError:
            return ValueError(f"SharedSpaceConfig.{name} must be {expected}, got {getattr(self, name)!r}")

        for name in ("cycles", "epochs_per_cycle", "batch_size", "latent_dim"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise bad(name, "a positive int")
        for name in ("lr", "std_floor"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise bad(name, "a positive finite number")
        for name in ("lambda_sim", "lambda_cross"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise bad(name, "a non-negative finite number")
        v = self.offset_weight
        if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise bad("offset_weight", "a positive finite number")
        v = self.val_fraction
        if isinstance(v, bool) or not (isinstance(v, (int, float)) and 0 < v < 1):
            raise bad("val_fraction", "in (0, 1)")
        for name in ("reinit_each_cycle", "realign", "dtw_parallel"):
            if not isinstance(getattr(self, name), bool):
                raise bad(name, "a bool")
        if self.initial_alignment not in ("linear", "phases"):
            raise bad("initial_alignment", "'linear' or 'phases'")
        if self.dtw_band is not None and (
            isinstance(self.dtw_band, bool) or not isinstance(self.dtw_band, int) or self.dtw_band < 0
        ):
            raise bad("dtw_band", "None or a non-negative int")
        if self.activation not in ACTIVATIONS:
            raise bad("activation", f"one of {sorted(ACTIVATIONS)}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise bad("seed", "a non-negative int")
        if isinstance(self.hidden, (str, bytes)) or not isinstance(self.hidden, Sequence) or any(
            isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in self.hidden
        ):
            raise bad("hidden", "a sequence of positive ints (e.g. [60, 60])")
        self.hidden = tuple(self.hidden)

    @classmethod
    def thesis(cls, **overrides: Any) -> SharedSpaceConfig:
        """The 2019 schedule: 12 cycles of 80 epochs at lr 1e-4 with DTW realignment between them."""
        return cls.from_dict({"cycles": 12, "epochs_per_cycle": 80, "lr": 1e-4, "realign": True, **overrides})

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SharedSpaceConfig:
        """Build from a dict (e.g. parsed JSON), rejecting unknown keys by name.

        Example:
            >>> from tbc.models import SharedSpaceConfig
            >>> SharedSpaceConfig.from_dict({"cycles": 2, "hidden": [32, 32]}).hidden
            (32, 32)
            >>> SharedSpaceConfig.from_dict({"cycle": 2})
            Traceback (most recent call last):
            ...
            ValueError: unknown SharedSpaceConfig fields ['cycle']; known: ...
        """
        if not isinstance(data, Mapping):
            raise TypeError(f"SharedSpaceConfig.from_dict needs a mapping, got {type(data).__name__}")
        known = sorted(f.name for f in fields(cls))
        unknown = sorted(set(data) - set(known))
        if unknown:
            raise ValueError(f"unknown SharedSpaceConfig fields {unknown}; known: {known}")
        return cls(**data)
