"""Push and Pick & Place: the object task on a plain table."""

from __future__ import annotations

from tbc.envs.tasks.base import Task

__all__ = ["PickAndPlaceTask", "PushTask"]


class PushTask(Task):
    """Push the object to a goal on the table (goals never lifted; Fetch keeps its fingers closed).

    Example:
        >>> from tbc.envs.tasks import PushTask, ObjectConfig
        >>> PushTask(ObjectConfig("sphere")).obj.shape
        'sphere'
    """

    name = "Push"
    grasping = False
    lifted_goals = False


class PickAndPlaceTask(Task):
    """Pick the object up and bring it to a goal; half of the goals are in the air.

    Example:
        >>> from tbc.envs.tasks import PickAndPlaceTask
        >>> PickAndPlaceTask().lifted_goals
        True
    """

    name = "PickAndPlace"
    grasping = True
    lifted_goals = True
