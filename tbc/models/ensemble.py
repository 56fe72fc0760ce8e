"""An ensemble of paired autoencoders that cross-decodes by averaging its members' translations.

Independently initialised autoencoders trained on the same twins misplace the decoded student state in
different directions (in the Fetch -> YuMi benchmarks, restarts of the same recipe differ by up to 0.4 in
zero-shot success). :class:`PairedAutoencoderEnsemble` averages the members' cross-decoded *raw* features,
so it plugs into :class:`tbc.transforms.CrossDecode` and :func:`tbc.pipeline.build_translator` wherever a
single :class:`~tbc.models.PairedAutoencoder` does. The members must translate between the same robots
with the same observation layouts.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import torch
from torch import nn

from tbc.models.paired_autoencoder import PairedAutoencoder

__all__ = ["PairedAutoencoderEnsemble", "load_translation_model"]


class PairedAutoencoderEnsemble(nn.Module):
    """Mean of several :class:`~tbc.models.PairedAutoencoder` translations.

    Args:
        members: At least one trained paired autoencoder; all with the same ``n_a``, ``n_b`` and layout.

    Raises:
        TypeError: If a member is not a :class:`~tbc.models.PairedAutoencoder`.
        ValueError: If there are no members, or their feature sizes or layouts differ.

    Example:
        >>> import torch
        >>> from tbc.models import PairedAutoencoder, PairedAutoencoderEnsemble
        >>> members = [PairedAutoencoder(3, 2, latent_dim=4) for _ in range(2)]
        >>> for m in members:
        ...     _ = m.fit_scalers(torch.randn(20, 3), torch.randn(20, 2))
        >>> ens = PairedAutoencoderEnsemble(members)
        >>> x = torch.randn(5, 3)
        >>> torch.allclose(ens.cross_a_to_b(x), (members[0].cross_a_to_b(x) + members[1].cross_a_to_b(x)) / 2)
        True
    """

    def __init__(self, members: Sequence[PairedAutoencoder]) -> None:
        super().__init__()
        members = list(members)
        if not members:
            raise ValueError("PairedAutoencoderEnsemble needs at least one member, got none")
        for i, m in enumerate(members):
            if not isinstance(m, PairedAutoencoder):
                raise TypeError(f"members[{i}] must be a PairedAutoencoder, got {type(m).__name__}")
        first = members[0]
        for i, m in enumerate(members[1:], start=1):
            if (m.n_a, m.n_b) != (first.n_a, first.n_b):
                raise ValueError(
                    f"members[{i}] translates {m.n_a} -> {m.n_b} features, members[0] {first.n_a} -> {first.n_b}"
                )
            if m.layout != first.layout:
                raise ValueError(f"members[{i}] has another observation layout than members[0]: "
                                 f"{m.layout!r} vs {first.layout!r}")
        self.members = nn.ModuleList(members)
        self.n_a, self.n_b, self.layout = first.n_a, first.n_b, first.layout

    def __len__(self) -> int:
        return len(self.members)

    def cross_a_to_b(self, x_a: torch.Tensor | np.ndarray) -> torch.Tensor:
        """Mean over members of ``decode_b(encode_a(x_a))`` (raw robot-b features)."""
        return torch.stack([m.cross_a_to_b(x_a) for m in self.members]).mean(0)

    def cross_b_to_a(self, x_b: torch.Tensor | np.ndarray) -> torch.Tensor:
        """Mean over members of ``decode_a(encode_b(x_b))`` (raw robot-a features)."""
        return torch.stack([m.cross_b_to_a(x_b) for m in self.members]).mean(0)

    @classmethod
    def load(cls, paths: Sequence[str | os.PathLike]) -> PairedAutoencoderEnsemble:
        """An ensemble of the models saved at ``paths`` (each by :meth:`PairedAutoencoder.save`)."""
        if isinstance(paths, (str, os.PathLike)):
            raise TypeError(f"paths must be a sequence of model files, got the single path {paths!r}")
        return cls([PairedAutoencoder.load(Path(p)) for p in paths])

    def extra_repr(self) -> str:
        return f"members={len(self.members)}, n_a={self.n_a}, n_b={self.n_b}"


def load_translation_model(
    paths: Sequence[str | os.PathLike], robots: Mapping[str, str] | None = None
) -> PairedAutoencoder | PairedAutoencoderEnsemble:
    """One saved paired autoencoder, or the ensemble of several, checked against the robots they will translate.

    Args:
        paths: Model files saved by :meth:`PairedAutoencoder.save` (one or more).
        robots: ``{"robot_a": teacher, "robot_b": student}`` robot names (``tbc.envs.REGISTRY[id].robot``); every
            file that records its robots must match them (files from before layouts recorded robots pass).

    Raises:
        ValueError: If ``paths`` is empty or a model belongs to another robot pair (the message names the file).
        FileNotFoundError: If a file is missing.

    Example:
        >>> import tempfile, pathlib, torch
        >>> from tbc.models import PairedAutoencoder, load_translation_model
        >>> m = PairedAutoencoder(4, 5, layout={"robot_a": "Fetch", "robot_b": "YumiConstrained"}, latent_dim=2)
        >>> _ = m.fit_scalers(torch.randn(8, 4), torch.randn(8, 5))
        >>> p = m.save(pathlib.Path(tempfile.mkdtemp()) / "m.pt")
        >>> type(load_translation_model([p, p], {"robot_a": "Fetch", "robot_b": "YumiConstrained"})).__name__
        'PairedAutoencoderEnsemble'
    """
    if isinstance(paths, (str, os.PathLike)):
        raise TypeError(f"paths must be a sequence of model files, got the single path {paths!r}")
    if not paths:
        raise ValueError("paths must name at least one model file")
    members = [PairedAutoencoder.load(Path(p)) for p in paths]
    if robots is not None:
        for path, member in zip(paths, members, strict=True):
            if member.layout and "robot_a" in member.layout:
                member.check_layout(robots, source=str(path))
    return members[0] if len(members) == 1 else PairedAutoencoderEnsemble(members)
