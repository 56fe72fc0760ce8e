"""Paired autoencoders with a shared latent space (Gupta et al. 2017; thesis §4.2).

One autoencoder per robot compresses that robot's per-step features (observation ⊕ desired goal) into
a latent code; a similarity loss pulls the codes of time-aligned steps of the two robots together, so
that ``decode_b(encode_a(x_a))`` translates a state of robot a into the equivalent state of robot b.

Architecture (defaults): encoder ``n -> 60 -> 60 -> 15`` with ReLU after each hidden layer and a linear
code layer; decoder mirrored (``15 -> 60 -> 60 -> n``) with a **linear** output (the 2019 code ended
the decoder with ``tanh``, which clipped decoded values to ±1 std). Inputs are standardised per feature
by a :class:`Standardizer` inside the model, so every public method takes and returns *raw* features.

Loss (on standardised features ``s``, for a batch of ``B`` aligned pairs)::

    recon_a = (1/B) Σ_batch Σ_features (dec_a(enc_a(s_a)) - s_a)²
    recon_b = (1/B) Σ_batch Σ_features (dec_b(enc_b(s_b)) - s_b)²
    sim     = (1/B) Σ_batch Σ_latent   (enc_a(s_a) - enc_b(s_b))²
    cross   = (1/B) Σ_batch [Σ_features (dec_b(enc_a(s_a)) - s_b)² / n_b + Σ_features (dec_a(enc_b(s_b)) - s_a)² / n_a] / 2
    total   = recon_a / n_a + recon_b / n_b + lambda_sim * sim + lambda_cross * cross
                                                         (lambda_sim = 2.0, lambda_cross = 0.0)

i.e. the reconstruction terms are per-element mean squared errors and the similarity term is the mean
(over the batch) squared Euclidean distance between the two codes. ``cross`` is the per-element error of
the translation itself (each decoder fed the *other* robot's code of the aligned pair). The thesis trains
without it (``lambda_cross = 0``, the default); it is computed only when ``lambda_cross > 0`` (otherwise
:class:`PairedLoss` holds ``cross=None``), so the thesis' loss costs no extra decoder passes. Optional
per-feature weights multiply each squared error of a robot's features in its ``recon`` and ``cross`` terms
(``weights_a`` / ``weights_b`` of :meth:`PairedAutoencoder.loss_standardized`; the thesis: none).

Example:
    >>> import torch
    >>> from tbc.models import PairedAutoencoder
    >>> model = PairedAutoencoder(4, 6, hidden=(8,), latent_dim=3)
    >>> model = model.fit_scalers(torch.randn(32, 4), torch.randn(32, 6))
    >>> model.cross_a_to_b(torch.randn(5, 4)).shape
    torch.Size([5, 6])
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch
from torch import nn
from torchrl.modules import MLP

from tbc._version import __version__
from tbc.models.safe_io import atomic_save, digest

__all__ = ["ACTIVATIONS", "PairedAutoencoder", "PairedLoss", "Standardizer", "normalize_layout"]

FILE_FORMAT = "tbc.PairedAutoencoder"
FILE_FORMAT_VERSION = 1

#: Activation names accepted by :class:`PairedAutoencoder` (names, so configs serialise to JSON).
ACTIVATIONS: dict[str, type[nn.Module]] = {
    "relu": nn.ReLU,
    "tanh": nn.Tanh,
    "elu": nn.ELU,
    "leaky_relu": nn.LeakyReLU,
}


def _as_float_tensor(x: Any, like: torch.Tensor, num_features: int, name: str) -> torch.Tensor:
    t = torch.as_tensor(x, dtype=like.dtype, device=like.device)
    if t.ndim == 0 or t.shape[-1] != num_features:
        raise ValueError(
            f"{name} must have {num_features} features in its last dimension, got shape {tuple(t.shape)}"
        )
    return t


class Standardizer(nn.Module):
    """Per-feature standardisation ``(x - mean) / std`` with the statistics stored as buffers.

    Fit it on the *training split only*. ``std`` is floored at ``std_floor`` so constant features (a
    fixed goal height, a locked joint) map to 0 instead of dividing by zero.

    Args:
        num_features: Number of features (last dimension).
        std_floor: Smallest std used (in the features' own units).

    Example:
        >>> import torch
        >>> from tbc.models import Standardizer
        >>> s = Standardizer(2).fit(torch.tensor([[0.0, 5.0], [2.0, 5.0]]))
        >>> s.mean.tolist(), s.std.tolist()
        ([1.0, 5.0], [1.0, 0.009999999776482582])
        >>> s(torch.tensor([[3.0, 5.0]])).tolist()
        [[2.0, 0.0]]
    """

    mean: torch.Tensor
    std: torch.Tensor
    fitted: torch.Tensor

    def __init__(self, num_features: int, std_floor: float = 1e-2) -> None:
        super().__init__()
        if isinstance(num_features, bool) or not isinstance(num_features, int) or num_features < 1:
            raise ValueError(f"num_features must be a positive int, got {num_features!r}")
        if not (isinstance(std_floor, (int, float)) and std_floor > 0 and np.isfinite(std_floor)):
            raise ValueError(f"std_floor must be a positive finite number, got {std_floor!r}")
        self.num_features = num_features
        self.std_floor = float(std_floor)
        self.register_buffer("mean", torch.zeros(num_features))
        self.register_buffer("std", torch.ones(num_features))
        self.register_buffer("fitted", torch.tensor(False))

    @property
    def is_fitted(self) -> bool:
        """Whether :meth:`fit` has been called (or fitted statistics were loaded)."""
        return bool(self.fitted)

    @torch.no_grad()
    def fit(self, x: torch.Tensor | np.ndarray) -> Standardizer:
        """Set mean and (population) std from samples ``x [N, num_features]``; returns ``self``.

        Raises:
            ValueError: If ``x`` is not ``[N >= 1, num_features]`` or holds NaN/inf.
        """
        t = _as_float_tensor(x, self.mean, self.num_features, "x").reshape(-1, self.num_features)
        if t.shape[0] == 0 or not torch.isfinite(t).all():
            raise ValueError(
                f"x must hold at least one finite sample, got shape {tuple(t.shape)} (or NaN/inf)"
            )
        t64 = t.double()
        self.mean.copy_(t64.mean(0))
        self.std.copy_(t64.std(0, unbiased=False).clamp_min(self.std_floor))
        self.fitted.fill_(True)
        return self

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Standardise raw features."""
        return (x - self.mean) / self.std

    def inverse(self, s: torch.Tensor) -> torch.Tensor:
        """Map standardised features back to raw units."""
        return s * self.std + self.mean

    def extra_repr(self) -> str:
        return f"num_features={self.num_features}, std_floor={self.std_floor}, fitted={self.is_fitted}"


class PairedLoss(NamedTuple):
    """The loss terms of one batch (see the module docstring for the exact definitions)."""

    total: torch.Tensor
    recon_a: torch.Tensor
    recon_b: torch.Tensor
    sim: torch.Tensor
    cross: torch.Tensor | None = None

    def as_floats(self) -> dict[str, float]:
        """The terms as plain floats (for logging); ``cross`` only when it was computed.

        Example:
            >>> import torch
            >>> from tbc.models import PairedLoss
            >>> PairedLoss(*(torch.tensor(float(i)) for i in range(5))).as_floats()
            {'total': 0.0, 'recon_a': 1.0, 'recon_b': 2.0, 'sim': 3.0, 'cross': 4.0}
        """
        return {k: float(v.detach()) for k, v in self._asdict().items() if v is not None}


def normalize_layout(
    layout: Mapping[str, Any] | None, n_a: int | None = None, n_b: int | None = None
) -> dict | None:
    """Check and normalise an observation layout to ``{"robot_a", "features_a", "robot_b", "features_b"}``.

    ``features_*`` may be a sequence of ``(name, dim)`` pairs or a ``{name: dim}`` mapping; the result
    holds lists of ``[name, dim]`` (JSON friendly). Keys that are absent stay absent (a partial layout
    is allowed as an *expected* layout on load). When ``n_a``/``n_b`` are given, the feature dims must
    sum to them.

    Raises:
        TypeError: If ``layout`` is not a mapping or a value has the wrong type.
        ValueError: On unknown keys, non-positive dims, or dims that do not sum to ``n_a``/``n_b``.

    Example:
        >>> from tbc.models import normalize_layout
        >>> normalize_layout({"robot_a": "Fetch", "features_a": {"observation": 25, "desired_goal": 3}}, n_a=28)
        {'robot_a': 'Fetch', 'features_a': [['observation', 25], ['desired_goal', 3]]}
    """
    if layout is None:
        return None
    if not isinstance(layout, Mapping):
        raise TypeError(f"layout must be a mapping, got {type(layout).__name__}")
    allowed = {"robot_a", "features_a", "robot_b", "features_b"}
    unknown = set(layout) - allowed
    if unknown:
        raise ValueError(f"layout has unknown keys {sorted(unknown)}; expected a subset of {sorted(allowed)}")
    out: dict[str, Any] = {}
    for side, n in (("a", n_a), ("b", n_b)):
        rkey, fkey = f"robot_{side}", f"features_{side}"
        if rkey in layout:
            if not isinstance(layout[rkey], str) or not layout[rkey]:
                raise TypeError(f"layout[{rkey!r}] must be a non-empty str, got {layout[rkey]!r}")
            out[rkey] = layout[rkey]
        if fkey in layout:
            feats = layout[fkey]
            items = list(feats.items()) if isinstance(feats, Mapping) else list(feats)
            norm = []
            for item in items:
                if not isinstance(item, Sequence) or isinstance(item, str) or len(item) != 2:
                    raise TypeError(f"layout[{fkey!r}] entries must be (name, dim) pairs, got {item!r}")
                name, dim = item
                if (
                    not isinstance(name, str)
                    or isinstance(dim, bool)
                    or not isinstance(dim, (int, np.integer))
                    or dim < 1
                ):
                    raise ValueError(
                        f"layout[{fkey!r}] entry {item!r}: expected (str name, positive int dim)"
                    )
                norm.append([name, int(dim)])
            if n is not None and sum(d for _, d in norm) != n:
                raise ValueError(
                    f"layout[{fkey!r}] dims sum to {sum(d for _, d in norm)}, but robot {side} has {n} features"
                )
            out[fkey] = norm
    return out


def _squared_error(pred: torch.Tensor, target: torch.Tensor, weights: torch.Tensor | None) -> torch.Tensor:
    """Batch mean of the (feature-weighted) squared error summed over features."""
    err = (pred - target).pow(2)
    return (err if weights is None else err * weights).sum(-1).mean()


class PairedAutoencoder(nn.Module):
    """Two autoencoders (robot a, robot b) with a shared latent space, standardisation included.

    Args:
        n_a: Number of per-step features of robot a (observation ⊕ desired goal).
        n_b: Number of per-step features of robot b.
        hidden: Hidden widths of the encoders (decoders use them reversed); ``()`` gives linear maps.
        latent_dim: Size of the shared code.
        activation: Hidden activation, one of :data:`ACTIVATIONS`.
        std_floor: Floor of the standardisers' std.
        layout: Optional observation layout ``{"robot_a": "Fetch", "features_a": [("observation", 25),
            ("desired_goal", 3)], "robot_b": ..., "features_b": ...}``, saved with the model and checked
            by :meth:`load`.

    Example:
        >>> import torch
        >>> from tbc.models import PairedAutoencoder
        >>> m = PairedAutoencoder(3, 2, latent_dim=4)
        >>> m.encode_a(torch.zeros(7, 3)).shape, m.decode_b(torch.zeros(7, 4)).shape
        (torch.Size([7, 4]), torch.Size([7, 2]))
    """

    def __init__(
        self,
        n_a: int,
        n_b: int,
        *,
        hidden: Sequence[int] = (60, 60),
        latent_dim: int = 15,
        activation: str = "relu",
        std_floor: float = 1e-2,
        layout: Mapping[str, Any] | None = None,
    ) -> None:
        super().__init__()
        for name, v in (("n_a", n_a), ("n_b", n_b), ("latent_dim", latent_dim)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name} must be a positive int, got {v!r}")
        hidden_t = tuple(hidden)
        if any(isinstance(h, bool) or not isinstance(h, (int, np.integer)) or h < 1 for h in hidden_t):
            raise ValueError(f"hidden must be a sequence of positive ints, got {hidden!r}")
        if activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}, got {activation!r}")
        self.n_a, self.n_b, self.latent_dim = int(n_a), int(n_b), int(latent_dim)
        self.hidden = tuple(int(h) for h in hidden_t)
        self.activation = activation
        self.layout = normalize_layout(layout, self.n_a, self.n_b)
        act = ACTIVATIONS[activation]
        self.scaler_a = Standardizer(self.n_a, std_floor)
        self.scaler_b = Standardizer(self.n_b, std_floor)

        def mlp(n_in: int, n_out: int, cells: tuple[int, ...]) -> MLP:
            return MLP(in_features=n_in, out_features=n_out, num_cells=list(cells), activation_class=act)

        self.encoder_a = mlp(self.n_a, self.latent_dim, self.hidden)
        self.encoder_b = mlp(self.n_b, self.latent_dim, self.hidden)
        self.decoder_a = mlp(self.latent_dim, self.n_a, self.hidden[::-1])
        self.decoder_b = mlp(self.latent_dim, self.n_b, self.hidden[::-1])

    # ------------------------------------------------------------------ config
    @property
    def config(self) -> dict[str, Any]:
        """Constructor arguments (JSON friendly), enough to rebuild the architecture."""
        return {
            "n_a": self.n_a,
            "n_b": self.n_b,
            "hidden": list(self.hidden),
            "latent_dim": self.latent_dim,
            "activation": self.activation,
            "std_floor": self.scaler_a.std_floor,
            "layout": self.layout,
        }

    def extra_repr(self) -> str:  # shown inside nn.Module's repr
        return f"n_a={self.n_a}, n_b={self.n_b}, hidden={self.hidden}, latent_dim={self.latent_dim}"

    @torch.no_grad()
    def reset_parameters(self) -> None:
        """Re-initialise every encoder/decoder layer (the standardisers are kept)."""
        for net in (self.encoder_a, self.encoder_b, self.decoder_a, self.decoder_b):
            for layer in net.modules():
                if isinstance(layer, nn.Linear):
                    layer.reset_parameters()

    def fit_scalers(
        self, x_a: torch.Tensor | np.ndarray, x_b: torch.Tensor | np.ndarray
    ) -> PairedAutoencoder:
        """Fit both standardisers (on the training split only); returns ``self``."""
        self.scaler_a.fit(x_a)
        self.scaler_b.fit(x_b)
        return self

    # ------------------------------------------------------------------ maps on raw features
    def encode_a(self, x_a: torch.Tensor | np.ndarray) -> torch.Tensor:
        """Raw features of robot a ``[..., n_a]`` -> latent ``[..., latent_dim]``."""
        return self.encoder_a(self.scaler_a(_as_float_tensor(x_a, self.scaler_a.mean, self.n_a, "x_a")))

    def encode_b(self, x_b: torch.Tensor | np.ndarray) -> torch.Tensor:
        """Raw features of robot b ``[..., n_b]`` -> latent ``[..., latent_dim]``."""
        return self.encoder_b(self.scaler_b(_as_float_tensor(x_b, self.scaler_b.mean, self.n_b, "x_b")))

    def decode_a(self, z: torch.Tensor | np.ndarray) -> torch.Tensor:
        """Latent ``[..., latent_dim]`` -> raw features of robot a."""
        return self.scaler_a.inverse(
            self.decoder_a(_as_float_tensor(z, self.scaler_a.mean, self.latent_dim, "z"))
        )

    def decode_b(self, z: torch.Tensor | np.ndarray) -> torch.Tensor:
        """Latent ``[..., latent_dim]`` -> raw features of robot b."""
        return self.scaler_b.inverse(
            self.decoder_b(_as_float_tensor(z, self.scaler_b.mean, self.latent_dim, "z"))
        )

    def cross_a_to_b(self, x_a: torch.Tensor | np.ndarray) -> torch.Tensor:
        """Translate raw robot-a features into raw robot-b features: ``decode_b(encode_a(x_a))``."""
        return self.decode_b(self.encode_a(x_a))

    def cross_b_to_a(self, x_b: torch.Tensor | np.ndarray) -> torch.Tensor:
        """Translate raw robot-b features into raw robot-a features: ``decode_a(encode_b(x_b))``."""
        return self.decode_a(self.encode_b(x_b))

    # ------------------------------------------------------------------ loss
    def loss_standardized(
        self, s_a: torch.Tensor, s_b: torch.Tensor, *, lambda_sim: float = 2.0, lambda_cross: float = 0.0,
        weights_a: torch.Tensor | None = None, weights_b: torch.Tensor | None = None,
    ) -> PairedLoss:
        """Loss of aligned pairs of *standardised* features ``s_a [B, n_a]``, ``s_b [B, n_b]``.

        See the module docstring for the exact definition of each term. ``weights_a [n_a]`` / ``weights_b
        [n_b]`` (optional) weight each feature's squared error in every term that reconstructs that robot's
        features (``recon_*`` and its half of ``cross``); ``None`` is a weight of 1 everywhere.
        """
        z_a = self.encoder_a(s_a)
        z_b = self.encoder_b(s_b)
        recon_a = _squared_error(self.decoder_a(z_a), s_a, weights_a)
        recon_b = _squared_error(self.decoder_b(z_b), s_b, weights_b)
        sim = (z_a - z_b).pow(2).sum(-1).mean()
        total = recon_a / self.n_a + recon_b / self.n_b + lambda_sim * sim
        if lambda_cross <= 0:
            return PairedLoss(total, recon_a, recon_b, sim)
        cross = (_squared_error(self.decoder_b(z_a), s_b, weights_b) / self.n_b
                 + _squared_error(self.decoder_a(z_b), s_a, weights_a) / self.n_a) / 2
        return PairedLoss(total + lambda_cross * cross, recon_a, recon_b, sim, cross)

    def loss(
        self, x_a: torch.Tensor | np.ndarray, x_b: torch.Tensor | np.ndarray, *, lambda_sim: float = 2.0,
        lambda_cross: float = 0.0,
    ) -> PairedLoss:
        """Loss of aligned pairs of raw features (standardised inside).

        Example:
            >>> import torch
            >>> from tbc.models import PairedAutoencoder
            >>> m = PairedAutoencoder(3, 2, hidden=(4,), latent_dim=2)
            >>> terms = m.loss(torch.randn(8, 3), torch.randn(8, 2))
            >>> sorted(terms.as_floats())
            ['recon_a', 'recon_b', 'sim', 'total']
            >>> sorted(m.loss(torch.randn(8, 3), torch.randn(8, 2), lambda_cross=1.0).as_floats())
            ['cross', 'recon_a', 'recon_b', 'sim', 'total']
        """
        s_a = self.scaler_a(_as_float_tensor(x_a, self.scaler_a.mean, self.n_a, "x_a"))
        s_b = self.scaler_b(_as_float_tensor(x_b, self.scaler_b.mean, self.n_b, "x_b"))
        if s_a.shape[:-1] != s_b.shape[:-1]:
            raise ValueError(
                f"x_a and x_b must hold the same number of pairs, got {tuple(s_a.shape)} and {tuple(s_b.shape)}"
            )
        return self.loss_standardized(s_a, s_b, lambda_sim=lambda_sim, lambda_cross=lambda_cross)

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | os.PathLike) -> Path:
        """Write config, layout, scalers and weights to ``path`` atomically (temp file + ``os.replace``).

        The file also holds the tbc version, a format version and a SHA-256 of config and weights that
        :meth:`load` verifies. A failed save leaves an existing file at ``path`` untouched.

        Returns:
            The path written.

        Example:
            >>> import tempfile, os, torch
            >>> from tbc.models import PairedAutoencoder
            >>> m = PairedAutoencoder(2, 2, hidden=(4,), latent_dim=2)
            >>> with tempfile.TemporaryDirectory() as d:
            ...     p = m.save(os.path.join(d, "ae.pt"))
            ...     m2 = PairedAutoencoder.load(p)
            >>> bool(torch.equal(m2.encode_a(torch.ones(1, 2)), m.encode_a(torch.ones(1, 2))))
            True
        """
        path = Path(path)
        payload = {
            "format": FILE_FORMAT,
            "format_version": FILE_FORMAT_VERSION,
            "tbc_version": __version__,
            "config": self.config,
            "state_dict": {k: v.detach().cpu().clone() for k, v in self.state_dict().items()},
        }
        payload["sha256"] = digest({"config": payload["config"], "state_dict": payload["state_dict"]})
        return atomic_save(payload, path)

    @classmethod
    def load(
        cls,
        path: str | os.PathLike,
        *,
        expected_layout: Mapping[str, Any] | None = None,
        map_location: str | torch.device = "cpu",
    ) -> PairedAutoencoder:
        """Load a model written by :meth:`save`, optionally checking its observation layout.

        Args:
            path: File written by :meth:`save`.
            expected_layout: Keys of a layout (see :class:`PairedAutoencoder`) that must match the
                file's, e.g. ``{"robot_a": "Fetch", "robot_b": "YuMi"}`` or a full layout.
            map_location: Device for the loaded tensors.

        Raises:
            FileNotFoundError: If ``path`` does not exist.
            ValueError: If the file is truncated, corrupt (unreadable, or its content does not match the
                checksum written with it), not a tbc paired-autoencoder file, of a newer format, or its
                layout does not match ``expected_layout`` (the message names the file and the mismatch).

        Example:
            >>> import tempfile, os
            >>> from tbc.models import PairedAutoencoder
            >>> lay = {"robot_a": "Fetch", "features_a": [("obs", 2)], "robot_b": "YuMi", "features_b": [("obs", 3)]}
            >>> with tempfile.TemporaryDirectory() as d:
            ...     p = PairedAutoencoder(2, 3, layout=lay).save(os.path.join(d, "ae.pt"))
            ...     try:
            ...         PairedAutoencoder.load(p, expected_layout={"robot_a": "Hand"})
            ...     except ValueError as e:
            ...         print(str(e).split(": ", 1)[1])
            layout mismatch: robot_a is 'Fetch' in the file, expected 'Hand'
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such paired-autoencoder file")
        try:
            payload = torch.load(path, map_location=map_location, weights_only=True)
        except Exception as e:  # truncated zip, random bytes, pickle errors ...
            raise ValueError(
                f"{path}: cannot read the paired-autoencoder file (truncated or corrupt?): {type(e).__name__}: {e}"
            ) from e
        if not isinstance(payload, dict) or payload.get("format") != FILE_FORMAT:
            found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
            raise ValueError(
                f"{path}: not a tbc paired-autoencoder file (format {found!r}, expected {FILE_FORMAT!r})"
            )
        version = payload.get("format_version")
        if not isinstance(version, int) or version > FILE_FORMAT_VERSION:
            raise ValueError(
                f"{path}: file format version {version!r} is not supported (this tbc {__version__} reads "
                f"<= {FILE_FORMAT_VERSION}); written by tbc {payload.get('tbc_version')!r}"
            )
        try:
            config = dict(payload["config"])
            model = cls(**config)
            model.load_state_dict(payload["state_dict"], strict=True)
        except (KeyError, TypeError, ValueError, RuntimeError) as e:
            raise ValueError(f"{path}: inconsistent paired-autoencoder file: {type(e).__name__}: {e}") from e
        if "sha256" in payload:  # structure first (more specific); files written before checksums have none
            try:
                actual = digest({"config": payload.get("config"), "state_dict": payload.get("state_dict")})
            except TypeError as e:
                raise ValueError(f"{path}: inconsistent paired-autoencoder file: {e}") from e
            if actual != payload["sha256"]:
                raise ValueError(
                    f"{path}: checksum mismatch: the weights or config differ from what was written "
                    f"(corrupt file; stored sha256 {str(payload['sha256'])[:12]}..., content {actual[:12]}...)"
                )
        model.to(map_location)
        if expected_layout is not None:
            model.check_layout(expected_layout, source=str(path))
        return model

    def check_layout(self, expected_layout: Mapping[str, Any], *, source: str = "model") -> None:
        """Raise ``ValueError`` (prefixed with ``source``) if the model's layout differs from ``expected_layout``.

        Only the keys present in ``expected_layout`` are compared; a swapped robot pair is reported as such.

        Example:
            >>> from tbc.models import PairedAutoencoder
            >>> m = PairedAutoencoder(2, 2, layout={"robot_a": "Fetch", "robot_b": "YuMi"})
            >>> m.check_layout({"robot_a": "Fetch"})
        """
        if expected_layout is None:
            raise TypeError("expected_layout must be a mapping, got None")
        expected = normalize_layout(expected_layout) or {}
        have = self.layout or {}
        ra, rb = have.get("robot_a"), have.get("robot_b")
        if expected.get("robot_a") == rb and expected.get("robot_b") == ra and ra != rb and ra is not None:
            raise ValueError(
                f"{source}: layout mismatch: robot pair is swapped (file has a={ra!r}, b={rb!r}; "
                f"expected a={expected['robot_a']!r}, b={expected['robot_b']!r})"
            )
        for key, want in expected.items():
            got = have.get(key)
            if got is None:
                raise ValueError(
                    f"{source}: layout mismatch: {key} is not recorded in the file, expected {want!r}"
                )
            if got != want:
                if key.startswith("features"):
                    diff = _describe_feature_diff(got, want)
                    raise ValueError(f"{source}: layout mismatch: {key} differs ({diff})")
                raise ValueError(
                    f"{source}: layout mismatch: {key} is {got!r} in the file, expected {want!r}"
                )


def _describe_feature_diff(got: list, want: list) -> str:
    for k, (g, w) in enumerate(zip(got, want, strict=False)):
        if g != w:
            return f"entry {k}: file has {tuple(g)}, expected {tuple(w)}"
    return f"file has {len(got)} entries {[tuple(g) for g in got]}, expected {len(want)} {[tuple(w) for w in want]}"
