"""Command-line helpers shared by the recipes in ``examples/`` and the benchmark scripts."""

from __future__ import annotations

import json
from typing import Any

__all__ = ["parse_overrides", "success_level"]


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """Turn ``--set KEY=VALUE`` arguments (values as JSON) into a dict of config overrides.

    Raises:
        ValueError: Naming the item that is not ``KEY=VALUE`` or whose value is not JSON.

    Example:
        >>> from tbc.cli import parse_overrides
        >>> parse_overrides(["batch_size=512", "hidden=[64, 64]"])
        {'batch_size': 512, 'hidden': [64, 64]}
        >>> parse_overrides(["batch_size"])
        Traceback (most recent call last):
        ...
        ValueError: --set expects KEY=VALUE, got 'batch_size'
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--set expects KEY=VALUE, got {item!r}")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            raise ValueError(f"--set {key}: value must be JSON, got {value!r}") from None
    return out


def success_level(text: str) -> float:
    """``argparse`` type of a success rate in ``(0, 1]`` (``--stop-at``).

    Raises:
        argparse.ArgumentTypeError: If ``text`` is not a number in ``(0, 1]``.

    Example:
        >>> from tbc.cli import success_level
        >>> success_level("0.9")
        0.9
    """
    import argparse

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a success rate in (0, 1], got {text!r}") from None
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a success rate in (0, 1], got {text!r}")
    return value
