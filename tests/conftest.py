"""Shared pytest configuration: one thread per process, offscreen GL, the free disk space in the header."""

from __future__ import annotations

import os
import shutil
import tempfile

os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import torch  # noqa: E402

torch.set_num_threads(1)


def pytest_report_header(config) -> str:
    """Free space where the tests write: a full disk makes checkpoint writes fail in odd ways."""
    free = shutil.disk_usage(tempfile.gettempdir()).free
    return f"tbc: {free / 2**30:.1f} GiB free in {tempfile.gettempdir()}"


def teacher_success(env_id: str, seeds: range, **make_kwargs) -> float:
    """Success at the last step of an env's scripted teacher over contiguous seeds."""
    import gymnasium as gym

    import tbc.envs  # noqa: F401
    from tbc.teachers import make_teacher
    from tbc.training import evaluate_policy

    env = gym.make(env_id, **make_kwargs)
    return evaluate_policy(make_teacher(env), env_id, episodes=len(seeds), seed=seeds.start, env=env)["success"]
