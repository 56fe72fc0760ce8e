"""Scripted teachers for every robot and task, usable as TorchRL policies or on gymnasium envs."""

from __future__ import annotations

from typing import Any

from tbc.teachers.base import ScriptedTeacher
from tbc.teachers.fetch import FetchPickAndPlaceTeacher, FetchPushTeacher
from tbc.teachers.hand import HandPickAndPlaceTeacher, HandPushTeacher
from tbc.teachers.yumi import YumiConstrainedTeacher, YumiFullTeacher

__all__ = [
    "FetchPickAndPlaceTeacher",
    "FetchPushTeacher",
    "HandPickAndPlaceTeacher",
    "HandPushTeacher",
    "ScriptedTeacher",
    "YumiConstrainedTeacher",
    "YumiFullTeacher",
    "make_teacher",
]

_TEACHERS: dict[tuple[str, str], type[ScriptedTeacher]] = {
    ("Fetch", "Push"): FetchPushTeacher,
    ("Fetch", "PickAndPlace"): FetchPickAndPlaceTeacher,
    ("Fetch", "PickAndPlaceButton"): FetchPickAndPlaceTeacher,
    ("Fetch", "PickAndPlacePlatform"): FetchPickAndPlaceTeacher,
    ("Hand", "Push"): HandPushTeacher,
    ("Hand", "PickAndPlace"): HandPickAndPlaceTeacher,
    ("HandTips", "Push"): HandPushTeacher,
    ("HandTips", "PickAndPlace"): HandPickAndPlaceTeacher,
    ("YumiConstrained", "Push"): YumiConstrainedTeacher,
    ("YumiConstrained", "PickAndPlace"): YumiConstrainedTeacher,
    ("YumiConstrained", "PickAndPlaceButton"): YumiConstrainedTeacher,
    ("YumiConstrained", "PickAndPlacePlatform"): YumiConstrainedTeacher,
    ("Yumi", "Push"): YumiFullTeacher,
    ("Yumi", "PickAndPlace"): YumiFullTeacher,
}


def make_teacher(env: Any, **kwargs: Any) -> ScriptedTeacher:
    """The scripted teacher for an env's robot and task.

    Args:
        env: A tbc gymnasium env (wrapped or not).
        **kwargs: Passed to the teacher (``noise``, ``seed``).

    Raises:
        ValueError: If no teacher exists for the robot and task.

    Example:
        >>> import gymnasium as gym
        >>> import tbc.envs
        >>> from tbc.teachers import make_teacher
        >>> type(make_teacher(gym.make("tbc/FetchPushSphere-v0"))).__name__
        'FetchPushTeacher'
    """
    u = getattr(env, "unwrapped", env)
    key = (u.robot.name, u.task.name)
    if key not in _TEACHERS:
        raise ValueError(f"no scripted teacher for robot {key[0]!r} and task {key[1]!r}; available: {sorted(_TEACHERS)}")
    return _TEACHERS[key](env, **kwargs)
