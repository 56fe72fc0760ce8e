"""tbc: Translated Behavior Cloning on TorchRL and MuJoCo.

Importing :mod:`tbc` is cheap: subpackages (``tbc.envs``, ``tbc.objectives`` ...) are imported on first
attribute access, so ``import tbc`` does not pull in torch, torchrl or mujoco.

Thread policy:
    tbc never changes the thread settings of *your* main process on import. Worker processes that tbc
    starts itself (env factories in collectors, process pools) call :func:`tbc.threads.limit_threads`
    with one thread, because on small machines PyTorch's default intra-op threads next to a busy core
    make small ops 80-200x slower. Examples and benchmarks call it explicitly in their ``main``.

Example:
    >>> import tbc
    >>> tbc.__version__
    '0.1.0'
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from tbc._version import __version__
from tbc.threads import limit_threads

_SUBPACKAGES = (
    "envs", "controllers", "teachers", "data", "models", "alignment", "modules", "replay", "transforms",
    "objectives", "collectors", "training",
)

__all__ = ["__version__", "limit_threads", *_SUBPACKAGES]

if TYPE_CHECKING:  # pragma: no cover
    from tbc import (  # noqa: F401
        alignment,
        collectors,
        controllers,
        data,
        envs,
        models,
        modules,
        objectives,
        replay,
        teachers,
        training,
        transforms,
    )


def __getattr__(name: str) -> Any:
    if name in _SUBPACKAGES:
        module = importlib.import_module(f"tbc.{name}")
        globals()[name] = module
        return module
    raise AttributeError(f"module 'tbc' has no attribute {name!r}")
