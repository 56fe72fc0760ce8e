"""Safe files: atomic writes and content checksums (nested dicts/lists of tensors, arrays, plain values).

* :func:`atomic_save` writes a ``torch.save`` file next to its destination and renames it into place, so a
  failed or killed save never leaves a half-written file at the destination (an existing file stays as
  it was).
* ``torch.load`` reads a file whose tensor bytes were flipped on disk without complaint, so tbc's model,
  demo and shared-space checkpoint files carry a SHA-256 of their content, computed by :func:`digest`
  before saving and verified after loading. The digest covers every key, value type, tensor dtype, shape
  and raw bytes; dict keys are visited sorted, so equal objects built in a different order agree.

Example:
    >>> import torch
    >>> from tbc.models.safe_io import digest
    >>> a = {"w": torch.ones(2, 3), "n": 3, "name": "fetch"}
    >>> digest(a) == digest({"name": "fetch", "n": 3, "w": torch.ones(2, 3)})
    True
    >>> digest(a) == digest({**a, "w": torch.ones(2, 3) * 2})
    False
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from tbc._io import atomic_write

__all__ = ["atomic_save", "digest"]


def _feed(h: Any, obj: Any) -> None:
    if isinstance(obj, torch.Tensor):
        t = obj.detach().cpu().contiguous()
        h.update(f"T{t.dtype}{tuple(t.shape)}".encode())
        if t.numel():
            h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes())
    elif isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        h.update(f"A{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    elif isinstance(obj, Mapping):
        h.update(f"D{len(obj)}".encode())
        for key in sorted(obj, key=repr):
            h.update(f"K{key!r}".encode())
            _feed(h, obj[key])
    elif isinstance(obj, (list, tuple)):
        h.update(f"L{type(obj).__name__}{len(obj)}".encode())
        for item in obj:
            _feed(h, item)
    elif obj is None or isinstance(obj, (bool, int, float, str, np.generic)):
        h.update(f"V{type(obj).__name__}:{obj!r}".encode())
    else:
        raise TypeError(f"cannot checksum an object of type {type(obj).__name__}")


def digest(obj: Any) -> str:
    """SHA-256 hex digest of a nested structure of tensors, arrays, dicts, lists and plain values.

    Args:
        obj: The object (e.g. a ``state_dict`` or a checkpoint payload without its digest).

    Returns:
        64 hex characters.

    Raises:
        TypeError: For a value that is none of the supported types.

    Example:
        >>> from tbc.models.safe_io import digest
        >>> len(digest([1, 2.5, None, "x"]))
        64
    """
    h = hashlib.sha256()
    _feed(h, obj)
    return h.hexdigest()


def atomic_save(obj: Any, path: str | os.PathLike) -> Path:
    """``torch.save(obj)`` to ``path`` atomically: temp file in the same folder, fsync, ``os.replace``.

    On any error (or a kill) before the rename the destination is untouched and the temp file is
    removed (after a kill, a ``.<name>.*.tmp`` file may remain; it is never read).

    Args:
        obj: What to save.
        path: Destination; its folder is created if needed.

    Returns:
        The destination path.

    Example:
        >>> import os, tempfile, torch
        >>> from tbc.models.safe_io import atomic_save
        >>> with tempfile.TemporaryDirectory() as d:
        ...     p = atomic_save({"x": torch.ones(2)}, os.path.join(d, "f.pt"))
        ...     sorted(os.listdir(d)), torch.load(p)["x"].tolist()
        (['f.pt'], [1.0, 1.0])
    """
    return atomic_write(path, lambda f: torch.save(obj, f), binary=True, fsync=True)
