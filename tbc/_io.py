"""Atomic file writes: a temporary file in the destination's folder, then one ``os.replace``.

The bottom of the package (it imports nothing from tbc): the run folders, twin datasets, shared-space
histories and saved models all write through it, so a kill or a full disk never leaves a half-written file
where a good one was.
"""

from __future__ import annotations

import errno
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_write", "atomic_write_text"]

# below this much free space, a failed write is reported as a full disk
_LOW_DISK_BYTES = 256 * 2**20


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

    Raises:
        OSError: ``errno.ENOSPC`` when ``write`` fails while less than 256 MiB are free on the destination's
            disk (a full disk shows up as unrelated errors, such as ``torch.save``'s "unexpected pos"); any
            other error of ``write`` is raised as it is.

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
    except BaseException as err:
        Path(tmp).unlink(missing_ok=True)
        free = _free_bytes(path.parent)
        if isinstance(err, Exception) and free is not None and free < _LOW_DISK_BYTES:
            # a full disk surfaces as odd errors (torch.save: "unexpected pos ..."); name the cause
            raise OSError(errno.ENOSPC, f"writing {path} failed with {free / 2**20:.0f} MiB free on its disk "
                                        f"({type(err).__name__}: {err})") from err
        raise
    return path


def _free_bytes(folder: Path) -> int | None:
    try:
        return shutil.disk_usage(folder).free
    except OSError:
        return None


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
