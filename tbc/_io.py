"""Atomic file writes: a temporary file in the destination's folder, then one ``os.replace``.

The bottom of the package (it imports nothing from tbc): the run folders, twin datasets, shared-space
histories and saved models all write through it, so a kill or a full disk never leaves a half-written file
where a good one was.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_write", "atomic_write_text"]


def atomic_write(path: str | os.PathLike, write: Callable[[IO[Any]], None], *, binary: bool = False,
                 fsync: bool = False) -> Path:
    """Call ``write(f)`` on a temporary file beside ``path``, then rename it to ``path``.

    On any error before the rename the destination is untouched and the temporary file is removed
    (after a kill, a ``.<name>.*.tmp`` file may remain; it is never read).

    Args:
        path: Destination; its folder is created if needed.
        write: Writes the content to the open file.
        binary: Open the temporary file in binary mode.
        fsync: Flush it to disk before the rename (for files that must survive a power cut).

    Returns:
        The destination path.

    Example:
        >>> import os, tempfile
        >>> from tbc._io import atomic_write
        >>> with tempfile.TemporaryDirectory() as d:
        ...     p = atomic_write(os.path.join(d, "f.bin"), lambda f: f.write(b"ok"), binary=True)
        ...     sorted(os.listdir(d)), p.read_bytes()
        (['f.bin'], b'ok')
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb" if binary else "w") as f:
            write(f)
            if fsync:
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(text: str, path: str | os.PathLike) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write`).

    Example:
        >>> import os, tempfile
        >>> from tbc._io import atomic_write_text
        >>> with tempfile.TemporaryDirectory() as d:
        ...     atomic_write_text('{"a": 1}', os.path.join(d, "x.json")).read_text()
        '{"a": 1}'
    """
    return atomic_write(path, lambda f: f.write(text))
