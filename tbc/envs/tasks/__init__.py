"""Robot-agnostic tasks: objects, goals, variants. A task takes a robot."""

from tbc.envs.tasks.base import ObjectConfig, Task
from tbc.envs.tasks.basic import PickAndPlaceTask, PushTask
from tbc.envs.tasks.button import ButtonTask
from tbc.envs.tasks.platform import PlatformTask

__all__ = ["ButtonTask", "ObjectConfig", "PickAndPlaceTask", "PlatformTask", "PushTask", "Task"]
