"""`ManipulationEnv`: a gymnasium goal-env made of a :class:`Robot` and a :class:`Task`."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium_robotics.core import GoalEnv

from tbc.envs.rewards import stepped_base_terms, stepped_reward
from tbc.envs.robot import Robot
from tbc.envs.task_spec import TaskSpec
from tbc.envs.tasks.base import Task

__all__ = ["ManipulationEnv", "goal_distance", "sparse_reward"]

_UNSTABLE_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL)


def goal_distance(achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
    """Euclidean distance over the last axis (batched)."""
    return np.linalg.norm(np.asarray(achieved_goal) - np.asarray(desired_goal), axis=-1)


def sparse_reward(achieved_goal: np.ndarray, desired_goal: np.ndarray, threshold: float = 0.05) -> np.ndarray:
    """0 where the goal is reached (distance < ``threshold``), -1 elsewhere; batched, float32."""
    return (goal_distance(achieved_goal, desired_goal) < threshold).astype(np.float32) - np.float32(1.0)


class ManipulationEnv(GoalEnv):
    """Goal-conditioned MuJoCo manipulation env: a robot, a task, sparse reward, table-frame task specs.

    Observations are dicts of float32 arrays ``observation`` (robot layout), ``achieved_goal`` (object
    position, world frame) and ``desired_goal`` (goal, world frame). ``info`` holds ``is_success``
    (numpy float32), ``sim_unstable`` (0-d numpy bool array) and, for the button task, ``button_pressed``.

    ``reset(options={"task": spec})`` replays a :class:`~tbc.envs.TaskSpec` (or its dict form); without it
    the env samples one from the robot's workspace. ``env.unwrapped.task_spec`` is the current spec.

    Args:
        robot: The robot (actuation and robot observation).
        task: The task (object, goal, variant logic).
        reward_type: ``"sparse"`` (0/-1), ``"dense"`` (minus the distance) or ``"stepped"`` (the thesis'
            shaped Pick & Place reward of the PPO baseline, :mod:`tbc.envs.rewards`; robots with a parallel
            gripper and grasping tasks only; ``info`` then holds ``stepped_base`` and ``grasped``).
        distance_threshold: Success radius in metres.
        render_mode: ``None`` or ``"rgb_array"`` (offscreen; set ``MUJOCO_GL=osmesa`` or ``egl`` on servers).
        width: Render width in pixels.
        height: Render height in pixels.

    Example:
        >>> import gymnasium as gym
        >>> import tbc.envs
        >>> push = gym.make("tbc/FetchPush-v0")
        >>> obs, _ = push.reset(seed=1)
        >>> spec = push.unwrapped.task_spec
        >>> other = gym.make("tbc/FetchPushSphere-v0")
        >>> obs2, _ = other.reset(seed=2, options={"task": spec})
        >>> bool(abs(obs2["desired_goal"] - obs["desired_goal"]).max() < 1e-6)
        True
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        robot: Robot,
        task: Task,
        *,
        reward_type: str = "sparse",
        distance_threshold: float = 0.05,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
    ) -> None:
        if reward_type not in ("sparse", "dense", "stepped"):
            raise ValueError(f"reward_type must be 'sparse', 'dense' or 'stepped', got {reward_type!r}")
        if not distance_threshold > 0:
            raise ValueError(f"distance_threshold must be > 0, got {distance_threshold!r}")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.robot, self.task = robot, task
        self.reward_type, self.distance_threshold = reward_type, float(distance_threshold)
        self.render_mode, self.width, self.height = render_mode, int(width), int(height)

        robot.configure(grasping=task.grasping)
        spec = robot.build_spec()
        task.add_to_spec(spec, robot)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        robot.bind(self.model, self.data)
        task.bind(self.model, self.data, robot)
        mujoco.mj_forward(self.model, self.data)
        if reward_type == "stepped":
            if not task.grasping:
                raise ValueError(f"reward_type 'stepped' is a Pick & Place reward; task {task.name} does not grasp")
            try:
                robot.finger_opening(self.data)
            except NotImplementedError as err:
                raise ValueError(f"reward_type 'stepped' needs a robot with a parallel gripper: {err}") from None
            self._robot_geoms = robot.robot_geom_mask(self.model)
        self._state_kind = mujoco.mjtState.mjSTATE_INTEGRATION
        self._initial_state = np.empty(mujoco.mj_stateSize(self.model, self._state_kind))
        mujoco.mj_getState(self.model, self.data, self._initial_state, self._state_kind)
        self.dt = robot.n_substeps * self.model.opt.timestep

        self.action_space = spaces.Box(-1.0, 1.0, shape=(robot.action_dim,), dtype=np.float32)
        box = lambda n: spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)  # noqa: E731
        self.observation_space = spaces.Dict(
            {"observation": box(robot.observation_dim), "achieved_goal": box(3), "desired_goal": box(3)}
        )
        self._renderer: mujoco.Renderer | None = None
        self._last_obs: dict[str, np.ndarray] | None = None

    # -- gymnasium API -----------------------------------------------------------------------
    @property
    def task_spec(self) -> TaskSpec:
        """The :class:`~tbc.envs.TaskSpec` of the current episode."""
        if self.task.spec is None:
            raise RuntimeError("no episode yet: call reset() first")
        return self.task.spec

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode: replay ``options["task"]`` (a TaskSpec or its dict) or sample one."""
        super().reset(seed=seed)
        options = dict(options or {})
        spec = options.pop("task", None)
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}; supported: ['task']")
        if spec is None:
            spec = self.task.sample_spec(self.np_random, self.robot)
        elif isinstance(spec, dict):
            spec = TaskSpec.from_dict(spec)
        elif not isinstance(spec, TaskSpec):
            raise TypeError(f"options['task'] must be a TaskSpec or dict, got {type(spec).__name__}")
        self.task.validate_spec(spec, self.robot)
        mujoco.mj_setState(self.model, self.data, self._initial_state, self._state_kind)
        self.task.apply_spec(self.model, self.data, spec)
        mujoco.mj_forward(self.model, self.data)
        if self.robot.on_reset(self.model, self.data, self.task, self.np_random):
            mujoco.mj_forward(self.model, self.data)
        self._clear_warnings()
        obs = self._get_obs()
        self._last_obs = obs
        return obs, self._info(obs, unstable=False)

    def step(self, action: np.ndarray):
        """One env step.

        Actions are clipped to [-1, 1]. A wrongly shaped or non-finite (NaN/inf) action raises
        ``ValueError`` before the simulation is touched. When MuJoCo detects an unstable state (bad
        qpos/qvel/qacc) during the step, the step returns the last stable observation with
        ``info["sim_unstable"]`` True and ``truncated`` True: the episode is over, call :meth:`reset`.
        """
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (self.robot.action_dim,):
            raise ValueError(f"action must have shape ({self.robot.action_dim},), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite (no NaN/inf), got {a.tolist()}")
        a = np.clip(a, -1.0, 1.0)
        self._clear_warnings()
        self.robot.apply_action(self.model, self.data, a)
        mujoco.mj_step(self.model, self.data, nstep=self.robot.n_substeps)
        self.robot.after_step(self.model, self.data)
        self.task.after_step(self.model, self.data)
        unstable = self._unstable()
        if unstable:
            obs = {k: v.copy() for k, v in self._last_obs.items()}
        else:
            obs = self._get_obs()
            self._last_obs = obs
        info = self._info(obs, unstable=unstable)
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        return obs, reward, False, bool(unstable), info

    def move_object(self, pos_table: np.ndarray) -> dict[str, np.ndarray]:
        """Teleport the task object to a table-frame position (orientation kept, velocity zeroed).

        For tools that re-synchronise a simulation with another one (``tbc.pipeline.Translator``'s
        ``retry``); the episode goes on from the new state. Returns the new observation.

        Example:
            >>> import gymnasium as gym
            >>> import numpy as np
            >>> import tbc.envs
            >>> env = gym.make("tbc/FetchPush-v0").unwrapped
            >>> _ = env.reset(seed=0)
            >>> obs = env.move_object(np.array([0.05, -0.1, 0.025]))
            >>> np.round(env.robot.to_table(obs["achieved_goal"]), 3).tolist()
            [0.05, -0.1, 0.025]
        """
        if self.task.spec is None:
            raise RuntimeError("no task yet: call reset() first")
        pos = np.asarray(pos_table, dtype=np.float64)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"pos_table must be a finite (3,) table-frame position, got {np.asarray(pos_table).tolist()}")
        self.task.move_object(self.data, pos)
        mujoco.mj_forward(self.model, self.data)
        self._last_obs = self._get_obs()
        return {k: v.copy() for k, v in self._last_obs.items()}

    def compute_reward(self, achieved_goal, desired_goal, info=None):
        """Batched reward: works on (..., 3) arrays, as HER needs."""
        if self.reward_type == "sparse":
            return sparse_reward(achieved_goal, desired_goal, self.distance_threshold)
        if self.reward_type == "stepped":
            if info is None:
                raise ValueError("reward_type 'stepped' needs the step's info (stepped_base, grasped)")
            return stepped_reward(achieved_goal, desired_goal, info, self.distance_threshold)
        return -goal_distance(achieved_goal, desired_goal).astype(np.float32)

    def render(self):
        """An RGB frame (H, W, 3) of the scene for ``render_mode="rgb_array"``, else ``None``."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, height=self.height, width=self.width)
            self._camera = mujoco.MjvCamera()
            self._camera.lookat[:] = self.robot.table_top_center + [0.0, 0.0, 0.1]
            self._camera.distance, self._camera.azimuth, self._camera.elevation = 1.6, 150.0, -30.0
        self._renderer.update_scene(self.data, camera=self._camera)
        return self._renderer.render()

    def close(self):
        """Release the renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- internals ---------------------------------------------------------------------------
    def _get_obs(self) -> dict[str, np.ndarray]:
        state = self.task.object_state(self.data)
        return {
            "observation": self.robot.observe(self.model, self.data, state).astype(np.float32),
            "achieved_goal": state.pos.astype(np.float32),
            "desired_goal": self.task.goal_world().astype(np.float32),
        }

    def _info(self, obs: dict[str, np.ndarray], *, unstable: bool) -> dict[str, Any]:
        d = goal_distance(obs["achieved_goal"], obs["desired_goal"])
        info = {"is_success": np.float32(d < self.distance_threshold), "sim_unstable": np.array(bool(unstable))}
        if hasattr(self.task, "pressed"):
            info["button_pressed"] = np.array(bool(self.task.pressed))
        if self.reward_type == "stepped":
            base, grasped = stepped_base_terms(self)
            info["stepped_base"], info["grasped"] = np.float32(base), np.float32(grasped)
        return info

    def _clear_warnings(self) -> None:
        # MuJoCo's auto-reset after a bad qpos/qvel/qacc zeroes the counters and then sets them to 1, so a
        # counter compared with its value before the step misses every instability after the first:
        # clear them before each step and test for > 0 after it.
        for w in _UNSTABLE_WARNINGS:
            self.data.warning[w].number = 0

    def _warning_count(self) -> int:
        return int(sum(self.data.warning[w].number for w in _UNSTABLE_WARNINGS))

    def _unstable(self) -> bool:
        return bool(self._warning_count() > 0 or not np.isfinite(self.data.qacc).all())
