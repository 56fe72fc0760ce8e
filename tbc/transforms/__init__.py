"""TorchRL transforms: cross-decoding teacher states into student targets."""

from tbc.transforms.cross_decode import CrossDecode

__all__ = ["CrossDecode"]
