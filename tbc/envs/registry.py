"""Gymnasium registration of every robot x task as ``tbc/<Robot><Task>-v0``."""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

from tbc.envs.base import ManipulationEnv
from tbc.envs.tasks import ButtonTask, ObjectConfig, PickAndPlaceTask, PlatformTask, PushTask

__all__ = ["ENV_IDS", "EnvEntry", "REGISTRY", "make_manipulation_env", "object_offset_slice", "register_all"]

# Task name -> (task class, object shape, long episode).
TASKS: dict[str, tuple[type, str, bool]] = {
    "Push": (PushTask, "box", False),
    "PushSphere": (PushTask, "sphere", False),
    "PickAndPlace": (PickAndPlaceTask, "box", False),
    "PickAndPlaceSphere": (PickAndPlaceTask, "sphere", False),
    "PickAndPlaceButton": (ButtonTask, "box", True),
    "PickAndPlacePlatform": (PlatformTask, "box", True),
}
ALL_TASKS = tuple(TASKS)
BASIC_TASKS = ("Push", "PushSphere", "PickAndPlace", "PickAndPlaceSphere")

# Robot name -> ("module:Class", supported tasks). Classes are imported only when an env is made, so
# registering the ids imports no robot module and one robot's dependencies never load for another.
# Object size/mass/friction are class attributes of each robot (``object_half_size``, ``object_mass``,
# ``object_friction``); episode lengths (default, button/platform) are in EPISODE_STEPS and must match
# the classes' ``max_episode_steps`` / ``long_episode_steps`` (a test checks).
ROBOTS: dict[str, tuple[str, tuple[str, ...]]] = {
    "Fetch": ("tbc.envs.fetch:FetchRobot", ALL_TASKS),
    "Hand": ("tbc.envs.hand:HandRobot", BASIC_TASKS),
    "HandTips": ("tbc.envs.hand:HandTipsRobot", ("Push", "PickAndPlace")),
    "YumiConstrained": ("tbc.envs.yumi:YumiConstrainedRobot", ALL_TASKS),
    "Yumi": ("tbc.envs.yumi:YumiRobot", BASIC_TASKS),
}
EPISODE_STEPS: dict[str, tuple[int, int]] = {"Fetch": (50, 80), "Hand": (100, 200), "HandTips": (100, 200),
                                             "YumiConstrained": (50, 80),
                                             "Yumi": (50, 80)}

SPHERE_RADIUS = 0.025
SPHERE_ROLLING_FRICTION = 0.003


@dataclass(frozen=True)
class EnvEntry:
    """One registered env: its id, robot and task names and default episode length."""

    env_id: str
    robot: str
    task: str
    max_episode_steps: int


def _robot_class(name: str) -> type:
    module, cls = ROBOTS[name][0].split(":")
    return getattr(importlib.import_module(module), cls)


def object_offset_slice(robot: str) -> tuple[int, int]:
    """``(start, stop)`` of ``object position - grasp point`` in a robot's observation vector.

    Example:
        >>> from tbc.envs.registry import object_offset_slice
        >>> object_offset_slice("Fetch"), object_offset_slice("YumiConstrained")
        ((6, 9), (24, 27))
    """
    if robot not in ROBOTS:
        raise ValueError(f"unknown robot {robot!r}; valid robots: {sorted(ROBOTS)}")
    start, stop = _robot_class(robot).object_offset
    return int(start), int(stop)


def make_manipulation_env(robot: str, task: str, robot_kwargs: dict[str, Any] | None = None, **kwargs: Any) -> ManipulationEnv:
    """Build the env for a robot and task name (the gymnasium entry point of every tbc id).

    Args:
        robot: Robot name, one of ``ROBOTS``.
        task: Task name, one of ``TASKS``.
        robot_kwargs: Keyword arguments for the robot class.
        **kwargs: Passed to :class:`~tbc.envs.ManipulationEnv` (``reward_type``, ``render_mode`` ...).

    Example:
        >>> from tbc.envs.registry import make_manipulation_env
        >>> env = make_manipulation_env("Fetch", "PushSphere")
        >>> env.task.obj.shape
        'sphere'
    """
    if robot not in ROBOTS:
        raise ValueError(f"unknown robot {robot!r}; valid robots: {sorted(ROBOTS)}")
    if task not in ROBOTS[robot][1]:
        raise ValueError(f"unknown task {task!r} for {robot}; valid tasks: {list(ROBOTS[robot][1])}")
    task_cls, shape, _ = TASKS[task]
    cls = _robot_class(robot)
    half = cls.object_half_size if shape == "box" else SPHERE_RADIUS
    friction = tuple(cls.object_friction)
    if shape == "sphere":  # rolling resistance of a ball on a felt-covered table
        friction = (friction[0], friction[1], SPHERE_ROLLING_FRICTION)
    obj = ObjectConfig(shape, half, cls.object_mass, friction)
    return ManipulationEnv(cls(**(robot_kwargs or {})), task_cls(obj), **kwargs)


def _entries() -> dict[str, EnvEntry]:
    out = {}
    for robot, (_, tasks) in ROBOTS.items():
        short, long = EPISODE_STEPS[robot]
        for task in tasks:
            env_id = f"tbc/{robot}{task}-v0"
            steps = long if TASKS[task][2] else short
            out[env_id] = EnvEntry(env_id, robot, task, steps)
    return out


REGISTRY: dict[str, EnvEntry] = _entries()
ENV_IDS: tuple[str, ...] = tuple(REGISTRY)


def register_all() -> None:
    """Register every id with gymnasium (idempotent; runs on ``import tbc.envs``)."""
    for entry in REGISTRY.values():
        if entry.env_id in gym.registry:
            continue
        gym.register(
            id=entry.env_id,
            entry_point="tbc.envs.registry:make_manipulation_env",
            max_episode_steps=entry.max_episode_steps,
            kwargs={"robot": entry.robot, "task": entry.task},
        )
