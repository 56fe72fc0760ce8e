"""Package-level checks: version, cheap import, thread policy."""

from __future__ import annotations

import subprocess
import sys

import pytest

import tbc


def test_version():
    assert isinstance(tbc.__version__, str) and tbc.__version__.count(".") == 2


def test_import_is_light():
    code = "import sys, tbc; print(int(any(m in sys.modules for m in ('torch', 'torchrl', 'mujoco'))))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "0"


def test_limit_threads_validates():
    with pytest.raises(ValueError, match="positive int"):
        tbc.limit_threads(0)
    with pytest.raises(ValueError):
        tbc.limit_threads(True)


def test_lazy_subpackage_and_unknown_attr():
    assert tbc.envs.ENV_IDS
    with pytest.raises(AttributeError):
        tbc.nope  # noqa: B018
