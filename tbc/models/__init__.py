"""Learned models of tbc: the paired autoencoders of the shared feature space and their training.

Example:
    >>> from tbc.models import PairedAutoencoder
    >>> PairedAutoencoder(28, 36).latent_dim
    15
"""

from __future__ import annotations

from tbc.models.ensemble import PairedAutoencoderEnsemble, load_translation_model
from tbc.models.paired_autoencoder import (
    ACTIVATIONS,
    PairedAutoencoder,
    PairedLoss,
    Standardizer,
    normalize_layout,
)
from tbc.models.shared_space import (
    SharedSpaceConfig,
    SharedSpaceResult,
    make_features,
    train_shared_space,
)

__all__ = [
    "ACTIVATIONS",
    "PairedAutoencoder",
    "PairedAutoencoderEnsemble",
    "PairedLoss",
    "SharedSpaceConfig",
    "SharedSpaceResult",
    "Standardizer",
    "make_features",
    "normalize_layout",
    "load_translation_model",
    "train_shared_space",
]
