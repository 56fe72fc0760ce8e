"""Goal-conditioned MuJoCo manipulation envs: robots, tasks, registration and the TorchRL factory.

Importing this package registers every ``tbc/<Robot><Task>-v0`` id with gymnasium.

Example:
    >>> import gymnasium as gym
    >>> import tbc.envs
    >>> "tbc/FetchPickAndPlace-v0" in tbc.envs.ENV_IDS
    True
"""

from tbc.envs.base import ManipulationEnv, goal_distance, sparse_reward
from tbc.envs.factory import make_env, reward_fn
from tbc.envs.registry import ENV_IDS, REGISTRY, object_offset_slice, register_all
from tbc.envs.robot import ObjectState, Robot
from tbc.envs.task_spec import TaskSpec, Workspace

register_all()

__all__ = [
    "ENV_IDS",
    "REGISTRY",
    "ManipulationEnv",
    "ObjectState",
    "Robot",
    "TaskSpec",
    "Workspace",
    "goal_distance",
    "make_env",
    "object_offset_slice",
    "register_all",
    "reward_fn",
    "sparse_reward",
]
