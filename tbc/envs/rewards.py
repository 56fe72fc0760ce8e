"""The thesis' shaped ("stepped") Pick & Place reward, used only by the PPO baseline.

With ``reward_type="stepped"`` a :class:`~tbc.envs.ManipulationEnv` pays, at every step (facts sheet,
"Shaped reward")::

    r = 0.05 [grip height > 3 cm] + 0.4 [|grip - obj| < 0.12] + 0.7 [|grip - obj| < 0.04] + 1.0 g
        + 0.5 g [|obj - goal| < 0.12] + 0.4 g [obj lifted > 2 mm] + 10 success

where ``g`` (grasped) is ``|object width - finger opening| < 5 mm`` and more than 2 contacts between the
object and the robot. Heights are measured from the table top (the 2019 code's world heights 0.43 and
0.427 on Fetch's table at 0.40 m, with the object resting at 0.425 m). The 2019 code counted "object
contacts" without naming the other body; counting every contact would make a box resting on the table
count as held, so tbc counts only robot-object contacts.

The goal-free terms depend on the simulator state, not only on the goals, so the env stores them in
``info`` (``stepped_base``, ``grasped``) and :func:`stepped_reward` adds the goal terms: the reward stays a
batched function of ``(achieved_goal, desired_goal, info)`` as gymnasium's goal-env API asks.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np

__all__ = ["STEPPED_WEIGHTS", "stepped_base_terms", "stepped_reward"]

# Term weights and thresholds of the 2019 shaped reward.
STEPPED_WEIGHTS = {
    "grip_high": 0.05, "near": 0.4, "close": 0.7, "grasped": 1.0, "grasped_near_goal": 0.5,
    "grasped_lifted": 0.4, "success": 10.0,
}
_GRIP_HEIGHT = 0.03      # gripper above the table top [m]
_NEAR, _CLOSE = 0.12, 0.04
_GOAL_NEAR = 0.12
_LIFTED = 0.002          # object centre above its resting height [m]
_GAP_TOL = 0.005
_MIN_CONTACTS = 3        # "more than 2"


def _robot_object_contacts(model: mujoco.MjModel, data: mujoco.MjData, obj_geom: int, robot_mask: np.ndarray) -> int:
    if data.ncon == 0:
        return 0
    geoms = np.asarray(data.contact.geom).reshape(-1, 2)
    a, b = geoms[:, 0], geoms[:, 1]
    return int(np.sum(((a == obj_geom) & robot_mask[b]) | ((b == obj_geom) & robot_mask[a])))


def stepped_base_terms(env: Any) -> tuple[float, bool]:
    """The goal-free part of the stepped reward and the grasp flag for the env's current state.

    Args:
        env: A bound :class:`~tbc.envs.ManipulationEnv` whose robot reports ``finger_opening``.

    Returns:
        ``(base, grasped)``: the sum of the terms that do not depend on the goal, and ``g``.
    """
    robot, task, data = env.robot, env.task, env.data
    grip = robot.grip_pos(data)
    obj = task.object_state(data).pos
    table_z = float(robot.table_top_center[2])
    d = float(np.linalg.norm(grip - obj))
    width = 2.0 * task.obj.half_size
    opening = robot.finger_opening(data)
    contacts = _robot_object_contacts(env.model, data, task.obj_geom, env._robot_geoms)
    grasped = abs(width - opening) < _GAP_TOL and contacts >= _MIN_CONTACTS
    lifted = obj[2] - table_z > task.rest_height() + _LIFTED
    w = STEPPED_WEIGHTS
    base = (w["grip_high"] * (grip[2] - table_z > _GRIP_HEIGHT) + w["near"] * (d < _NEAR) + w["close"] * (d < _CLOSE)
            + grasped * (w["grasped"] + w["grasped_lifted"] * lifted))
    return float(base), bool(grasped)


def _info_arrays(info: Any) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(info, Mapping):
        if "stepped_base" not in info or "grasped" not in info:
            raise ValueError("the stepped reward needs info['stepped_base'] and info['grasped'] from env.step")
        return np.asarray(info["stepped_base"], dtype=np.float32), np.asarray(info["grasped"], dtype=np.float32)
    if isinstance(info, Sequence | np.ndarray) and not isinstance(info, str):
        parts = [_info_arrays(i) for i in info]
        return (np.array([p[0] for p in parts], dtype=np.float32), np.array([p[1] for p in parts], dtype=np.float32))
    raise TypeError(f"info must be a dict (or a sequence of dicts) from env.step, got {type(info).__name__}")


def stepped_reward(achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any, threshold: float = 0.05) -> np.ndarray:
    """Batched stepped reward: ``info``'s goal-free part plus the goal terms.

    Args:
        achieved_goal: Object positions ``(..., 3)``.
        desired_goal: Goals ``(..., 3)``.
        info: The step's ``info`` dict (or a sequence of them, or a dict of arrays), holding
            ``stepped_base`` and ``grasped``.
        threshold: Success radius [m].

    Example:
        >>> import numpy as np
        >>> from tbc.envs.rewards import stepped_reward
        >>> info = {"stepped_base": np.float32(2.15), "grasped": np.float32(1.0)}
        >>> round(float(stepped_reward(np.zeros(3), np.array([0.0, 0.0, 0.01]), info)), 2)
        12.65
    """
    base, grasped = _info_arrays(info)
    d = np.linalg.norm(np.asarray(achieved_goal) - np.asarray(desired_goal), axis=-1)
    w = STEPPED_WEIGHTS
    out = base + w["grasped_near_goal"] * grasped * (d < _GOAL_NEAR) + w["success"] * (d < threshold)
    return np.asarray(out, dtype=np.float32)
