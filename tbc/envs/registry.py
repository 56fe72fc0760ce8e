"""Gymnasium registration of every robot x task as ``tbc/<Robot><Task>-v0``."""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

from tbc.envs.base import ManipulationEnv
from tbc.envs.tasks import ButtonTask, ObjectConfig, PickAndPlaceTask, PlatformTask, PushTask

__all__ = ["ENV_IDS", "EnvEntry", "REGISTRY", "make_manipulation_env", "register_all"]

# Robot name -> "module:Class" (imported lazily so one robot's dependencies never load for another).
ROBOTS: dict[str, str] = {"Fetch": "tbc.envs.fetch:FetchRobot"}

# Task name -> (task class, object shape, long episode).
TASKS: dict[str, tuple[type, str, bool]] = {
    "Push": (PushTask, "box", False),
    "PushSphere": (PushTask, "sphere", False),
    "PickAndPlace": (PickAndPlaceTask, "box", False),
    "PickAndPlaceSphere": (PickAndPlaceTask, "sphere", False),
    "PickAndPlaceButton": (ButtonTask, "box", True),
    "PickAndPlacePlatform": (PlatformTask, "box", True),
}

# Per-robot objects: (cube half edge, mass, friction); spheres use radius 0.025 and the same mass.
OBJECTS: dict[str, tuple[float, float, tuple[float, float, float]]] = {
    "Fetch": (0.025, 2.0, (1.0, 0.005, 0.0001)),
}

LONG_EPISODE = {"Fetch": 80}


@dataclass(frozen=True)
class EnvEntry:
    """One registered env: its id, robot and task names and default episode length."""

    env_id: str
    robot: str
    task: str
    max_episode_steps: int


def _robot_class(name: str) -> type:
    module, cls = ROBOTS[name].split(":")
    return getattr(importlib.import_module(module), cls)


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
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; valid tasks: {sorted(TASKS)}")
    task_cls, shape, _ = TASKS[task]
    half, mass, friction = OBJECTS[robot]
    obj = ObjectConfig("box", half, mass, friction) if shape == "box" else ObjectConfig("sphere", 0.025, mass, friction)
    return ManipulationEnv(_robot_class(robot)(**(robot_kwargs or {})), task_cls(obj), **kwargs)


def _entries() -> dict[str, EnvEntry]:
    out = {}
    for robot in ROBOTS:
        default_len = getattr(_robot_class(robot), "max_episode_steps", 50)
        for task, (_, _, long) in TASKS.items():
            env_id = f"tbc/{robot}{task}-v0"
            steps = LONG_EPISODE.get(robot, default_len) if long else default_len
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
