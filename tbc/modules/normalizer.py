"""Running per-feature standardisation of observations and goals.

DDPG + HER standardises the observation and the goal with statistics collected from the data seen so
far, then clips the result (HER baselines: ``clip((x - mean) / std, -5, 5)`` with ``std >= 0.01``).
:class:`RunningNormalizer` keeps those statistics in float64 buffers, so they are part of
``state_dict()`` (and of any checkpoint of a module holding it), are moved by ``.to(device)`` and are
never touched by an optimiser.

The statistics are only changed by :meth:`RunningNormalizer.update`, which merges a batch into the
running moments with the parallel form of Welford's algorithm (Chan et al.). The update is done in
place, so every module and every TorchRL loss that holds (a reference to) the same buffers sees the
new statistics at once.
"""

from __future__ import annotations

import torch
from torch import nn

__all__ = ["RunningNormalizer"]


class RunningNormalizer(nn.Module):
    """Standardise features with a running mean and standard deviation, then clip.

    ``forward(x) = clamp((x - mean) / max(std, eps), -clip, clip)`` over the last dimension of ``x``.
    Before the first :meth:`update` (``count == 0``) the mean is 0 and the std is 1, so the module only
    clips.

    Args:
        num_features: Size of the last dimension of the inputs.
        clip: Clip range of the normalised output (``None`` disables clipping). Defaults to 5.
        eps: Lower bound of the standard deviation (a constant feature is mapped to 0, not to
            ``inf``). Defaults to 0.01 as in HER baselines.

    Raises:
        ValueError: If ``num_features`` is not a positive int, ``clip`` is not positive or ``eps``
            is not positive.

    Example:
        >>> import torch
        >>> from tbc.modules.normalizer import RunningNormalizer
        >>> norm = RunningNormalizer(2, clip=5.0)
        >>> norm.update(torch.tensor([[0.0, 10.0], [2.0, 30.0]]))
        >>> norm.mean
        tensor([ 1., 20.], dtype=torch.float64)
        >>> norm.std
        tensor([ 1., 10.], dtype=torch.float64)
        >>> norm(torch.tensor([[1.0, 40.0]]))
        tensor([[0., 2.]])
        >>> sorted(norm.state_dict())
        ['count', 'm2', 'mean']
    """

    count: torch.Tensor
    mean: torch.Tensor
    m2: torch.Tensor

    def __init__(self, num_features: int, *, clip: float | None = 5.0, eps: float = 1e-2) -> None:
        super().__init__()
        if isinstance(num_features, bool) or not isinstance(num_features, int) or num_features < 1:
            raise ValueError(f"num_features must be a positive int, got {num_features!r}")
        if clip is not None and not (float(clip) > 0):
            raise ValueError(f"clip must be a positive float or None, got {clip!r}")
        if not (float(eps) > 0):
            raise ValueError(f"eps must be a positive float, got {eps!r}")
        self.num_features = num_features
        self.clip = None if clip is None else float(clip)
        self.eps = float(eps)
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        self.register_buffer("mean", torch.zeros(num_features, dtype=torch.float64))
        self.register_buffer("m2", torch.zeros(num_features, dtype=torch.float64))

    @property
    def var(self) -> torch.Tensor:
        """Population variance per feature (float64; 1 before the first update)."""
        return torch.where(self.count > 0, self.m2 / self.count.clamp_min(1.0), torch.ones_like(self.m2))

    @property
    def std(self) -> torch.Tensor:
        """Standard deviation per feature (float64, not yet bounded by ``eps``)."""
        return self.var.sqrt()

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Merge a batch of samples into the running statistics (in place).

        Args:
            x: Tensor of shape ``[..., num_features]``; every leading index is one sample. An empty
                batch is a no-op.

        Raises:
            TypeError: If ``x`` is not a floating-point tensor.
            ValueError: If the last dimension of ``x`` is not ``num_features`` or ``x`` holds a
                non-finite value.

        Example:
            >>> import torch
            >>> from tbc.modules.normalizer import RunningNormalizer
            >>> norm = RunningNormalizer(1)
            >>> norm.update(torch.tensor([[1.0], [3.0]]))
            >>> norm.update(torch.tensor([[5.0]]))
            >>> float(norm.count), float(norm.mean[0])
            (3.0, 3.0)
        """
        if not isinstance(x, torch.Tensor) or not x.is_floating_point():
            raise TypeError(f"update expects a floating-point torch.Tensor, got {type(x).__name__}")
        if x.ndim == 0 or x.shape[-1] != self.num_features:
            raise ValueError(
                f"update expects a tensor of shape [..., {self.num_features}], got {tuple(x.shape)}"
            )
        x = x.detach().reshape(-1, self.num_features).to(device=self.mean.device, dtype=torch.float64)
        n_b = x.shape[0]
        if n_b == 0:
            return
        if not bool(torch.isfinite(x).all()):
            raise ValueError("update got non-finite values (nan or inf)")
        mean_b = x.mean(0)
        m2_b = (x - mean_b).pow(2).sum(0)
        n_a = self.count.clone()
        total = n_a + n_b
        delta = mean_b - self.mean
        self.mean.add_(delta * (n_b / total))
        self.m2.add_(m2_b + delta.pow(2) * (n_a * n_b / total))
        self.count.copy_(total)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Normalise ``x`` (shape ``[..., num_features]``) with the current statistics.

        The output has the dtype of ``x``; gradients flow to ``x`` (not into the statistics).

        Example:
            >>> import torch
            >>> from tbc.modules.normalizer import RunningNormalizer
            >>> RunningNormalizer(1, clip=1.0)(torch.tensor([[3.0]]))
            tensor([[1.]])
        """
        mean = self.mean.to(x.dtype)
        std = self.std.clamp_min(self.eps).to(x.dtype)
        out = (x - mean) / std
        if self.clip is not None:
            out = out.clamp(-self.clip, self.clip)
        return out

    def extra_repr(self) -> str:
        return f"{self.num_features}, clip={self.clip}, eps={self.eps}"
