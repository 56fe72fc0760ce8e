"""Shared pytest configuration: one thread per process, offscreen GL."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import torch  # noqa: E402

torch.set_num_threads(1)
