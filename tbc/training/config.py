"""`DDPGConfig`: every knob of a DDPG + HER (+ BC) run, validated up front."""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field, fields
from typing import Any

from tbc.collectors import BACKENDS as _BACKENDS

__all__ = ["DDPGConfig"]

_DEVICE = re.compile(r"auto|cpu|cuda(:\d+)?")


# options of earlier versions that were measured, not kept and removed, with the value that meant "off"
REMOVED_OPTIONS: dict[str, Any] = {"residual_scale": 0.0, "guide_cycles": 0}


@dataclass
class DDPGConfig:
    """Configuration of :func:`tbc.training.train_ddpg` (defaults: the 2018 HER baselines, one worker).

    Args:
        env_id: Registered env id.
        seed: Seed of networks, exploration and env resets.
        total_frames: Env steps of training.
        episodes_per_cycle: Episodes collected between update phases.
        updates_per_cycle: Gradient updates per cycle.
        batch_size: Agent transitions per update.
        buffer_size: Agent replay capacity (transitions).
        her_ratio: Share of relabelled samples.
        demo_her_ratio: Share of relabelled samples of the demo buffer (``None``: ``her_ratio``). ``0``
            clones each demo action for the goal it was taken for, which suits demos kept only when they
            succeeded; relabelled demo rows teach reaching wherever the demo's object went.
        gamma: Discount.
        actor_lr: Adam learning rate of the actor.
        critic_lr: Adam learning rate of the critic.
        polyak: Target update ``target = polyak * target + (1 - polyak) * online``, once per cycle.
        hidden: Hidden widths of actor and critic.
        critic_layer_norm: A LayerNorm after each hidden layer of the critic, before its activation (as
            in RLPD and CrossQ); off by default (HER baselines), so saved configs keep their meaning.
        num_critics: Q networks in the critic; 2 gives TD3's clipped double Q (every head regresses to the
            smallest head's target, the actor follows head 0; see :class:`~tbc.objectives.DDPGBCLoss`).
            Defaults to 1 (HER-DDPG).
        action_l2: Weight of the action penalty in the actor loss.
        noise_sigma: Gaussian exploration noise.
        random_eps: Probability of a uniform random action while collecting (at step 0 when
            ``random_eps_final`` is set).
        random_eps_final: Anneal the share of random actions linearly from ``random_eps`` at step 0 to
            this value at ``random_eps_frames`` online env steps, constant after (``None``: constant
            ``random_eps``). A random action also randomises the gripper, so a high share drops what the
            policy holds: the scripted Fetch Pick & Place teacher with ``noise_sigma=0.2`` solves 0.93 of
            its goals in the air with ``random_eps=0``, 0.31 with 0.1 and 0.02 with 0.3
            (``benchmarks/diagnostics/teacher_exploration.py``).
        random_eps_frames: Online env steps of that annealing (needs ``random_eps_final``).
        random_repeat: Steps each random action is held (temporally extended exploration; ``random_eps``
            is then the probability that a step starts one). 1: a fresh draw per step (HER baselines).
        eval_every: Env steps between evaluations.
        eval_episodes: Fixed evaluation episodes (seeds ``eval_seed ...``).
        eval_seed: First evaluation seed (disjoint from training seeds).
        checkpoint_every: Env steps between checkpoints (0: only at the end).
        demo_batch_size: Demo transitions per update (0: no demos, plain DDPG).
        bc_coef: Initial weight of the BC loss.
        bc_final: Final BC weight of an annealed schedule.
        bc_schedule: ``"constant"``, ``"linear"`` or ``"exponential"``.
        bc_steps: Updates over which the BC weight anneals.
        q_filter: Clone demo actions only where the critic prefers them.
        pretrain_updates: Updates on demo batches alone (critic and BC) before any interaction.
        pretrain_actor: How the actor learns during those updates: ``"ddpg_bc"`` (the online loss: DDPG
            actor loss plus Q-filtered BC, as the critic is still untrained the filter is close to random)
            or ``"bc"`` (plain behaviour cloning of every demo action; the critic learns by TD as before,
            with a target update every ``updates_per_cycle`` updates).
        actor_frozen_frames: For the first this many online env steps only the critic learns: the actor
            keeps its (pre-trained) weights and the BC schedule waits, so the first actor gradients come from
            a critic that has seen the policy's own data (a critic warm-up; 0: off).
        normalizer_frozen_frames: For the first this many online env steps the observation and goal
            normalisers are not updated from collected data (with demos: they keep the demos' statistics,
            the inputs a BC-pre-trained actor was fitted on; 0: off).
        anchor_coef: Weight (relative to the BC weight of the moment) of an anchor to the policy as it
            was after pre-training, ``|pi(s) - pi_ref(s)|^2`` on every batch row
            (:class:`~tbc.objectives.DDPGBCLoss`); 0: off.
        n_steps: Length of the HER-relabelled returns of the agent buffer's samples (1: one-step TD, as
            HER baselines; see :class:`tbc.replay.EpisodeHERReplayBuffer`); demo rows stay one-step.
        n_steps_frames: Use the ``n_steps`` returns only for the first this many online env steps, one-step
            returns after (0: for the whole run). n-step returns spread a rare success back faster, which
            helps a run take off, but their off-policy bias slows the climb once it has.
        replay_priority: How the agent buffer draws episodes: ``"uniform"`` (HER baselines) or
            ``"goal_motion"`` (in proportion to how far the achieved goal travelled, see
            :class:`tbc.replay_priority.GoalMotionPriority`).
        motion_clip: Path length (m) beyond which ``"goal_motion"`` favours an episode no more.
        motion_axis_weights: Scale of each goal component in ``"goal_motion"``'s path length (``None``:
            all 1; ``(1, 1, 3)`` favours episodes that lifted the object, see
            :class:`tbc.replay_priority.GoalMotionPriority`).
        motion_floor: Priority of an episode whose goal never moved under ``"goal_motion"`` (``None``:
            ``motion_clip / 10``); with a larger ``motion_clip`` a smaller floor keeps the early pull towards
            the episodes that moved the object at all.
        policy_delay: The actor learns on every ``policy_delay``-th update of a cycle (the first one
            included) and the critic on all of them: TD3's delayed policy update (Fujimoto et al. 2018). An
            update without the actor costs about half of one with it (6.93 against 12.53 ms for the default
            networks here, ``benchmarks/results/update_cost_policy_delay.json``), so ``2`` trains 1.3x faster;
            on FetchPush it also learned more slowly (``docs/lab.md``). The BC schedule advances with the
            actor's updates. 1 (the default): every update trains both.
        fused_adam: Use ``torch.optim.Adam(fused=True)`` (one kernel per step over all parameters):
            1.2x faster updates measured on this CPU (``benchmarks/results/update_cost_update.json``), other
            rounding than the default Adam, so runs differ from unfused ones bit for bit. Off by default so
            that configs saved before the field existed keep meaning what they trained with.
        make_kwargs: Extra keyword arguments for the env.
        reward_threshold: Success radius (m) of the *training* reward only: the collection envs get it as
            ``distance_threshold`` (so the rewards they store and the HER relabelling use it, and
            :func:`tbc.pipeline.train_tbc` recomputes the demos' stored rewards with it), while evaluation
            keeps the env's own radius (``make_kwargs``, 0.05 by default). A radius below the evaluated one
            asks the policy to end nearer the goal than it is scored on: 0.03 took YumiConstrainedPush from
            scratch to 0.9 in 100 k / 90 k / 100 k steps against 120 k / 130 k / 120 k (seeds 0-2, polyak 0.8),
            and did not speed TBC (``docs/lab.md``). ``None`` (the default): the env's.
        device: Learner device (networks, optimisers, replay storage, losses): ``"auto"`` (CUDA when
            available, else CPU), ``"cpu"``, ``"cuda"`` or ``"cuda:N"``. Collection always runs on CPU.
        collector: Collection backend of :func:`tbc.collectors.make_collector`: ``"single"`` (one env in
            this process), ``"multisync"`` (local worker processes), ``"multiasync"`` (local worker processes
            that collect the next cycle while the learner updates: about twice the speed on two cores, one
            cycle of policy lag, not bit-reproducible) or ``"ray"`` (Ray actors).
        num_workers: Collector workers (1 for ``"single"``); ``episodes_per_cycle`` must be a multiple,
            so that every worker collects whole episodes.
        num_envs: Envs each collector process steps side by side, as one
            :class:`~tbc.envs.batched.BatchedGoalEnv` (1: one :func:`tbc.envs.make_env` env).
            ``episodes_per_cycle`` must be a multiple of ``num_workers * num_envs``. The cycle's episodes are
            the same (whole episodes, the current policy, no lag) but cost less time per env step: with 2,
            2.08 against 3.12 ms per collected FetchPush step (1.50x; 4: 1.83x;
            ``benchmarks/results/collection_cost.json``). The envs' random streams differ from
            ``num_envs=1``, so runs are not bit-identical to it. Learning: the ``fetch_push`` recipe with 2 reached
            0.9 on FetchPush at 200 k / 200 k / 180 k steps (seeds 0-2; 160 k / 160 k / not within 200 k with 1;
            ``docs/lab.md``, *Several envs in one collector process*).
        ray_address: Ray cluster to join with ``collector="ray"`` (``"auto"`` on a cluster node,
            ``"ray://head:10001"`` for Ray Client); ``None`` starts a local Ray instance unless this
            process already called ``ray.init``.

    Example:
        >>> from tbc.training import DDPGConfig
        >>> cfg = DDPGConfig.from_dict({"env_id": "tbc/FetchPush-v0", "total_frames": 1000})
        >>> cfg.batch_size
        256
        >>> DDPGConfig.from_dict({"env_id": "tbc/FetchPush-v0", "batchsize": 3})
        Traceback (most recent call last):
        ...
        ValueError: unknown DDPGConfig fields ['batchsize']; known: ...
    """

    env_id: str
    seed: int = 0
    total_frames: int = 200_000
    episodes_per_cycle: int = 2
    updates_per_cycle: int = 40
    batch_size: int = 256
    buffer_size: int = 1_000_000
    her_ratio: float = 0.8
    demo_her_ratio: float | None = None
    gamma: float = 0.98
    actor_lr: float = 1e-3
    critic_lr: float = 1e-3
    polyak: float = 0.95
    hidden: tuple[int, ...] = (256, 256, 256)
    critic_layer_norm: bool = False
    num_critics: int = 1
    action_l2: float = 1.0
    noise_sigma: float = 0.2
    random_eps: float = 0.3
    random_eps_final: float | None = None
    random_eps_frames: int = 0
    random_repeat: int = 1
    eval_every: int = 10_000
    eval_episodes: int = 100
    eval_seed: int = 1_000_000
    checkpoint_every: int = 0
    demo_batch_size: int = 0
    bc_coef: float = 1.0
    bc_final: float = 0.0
    bc_schedule: str = "constant"
    bc_steps: int = 1
    q_filter: bool = True
    pretrain_updates: int = 0
    pretrain_actor: str = "ddpg_bc"
    anchor_coef: float = 0.0
    actor_frozen_frames: int = 0
    normalizer_frozen_frames: int = 0
    fused_adam: bool = False
    policy_delay: int = 1
    n_steps: int = 1
    n_steps_frames: int = 0
    replay_priority: str = "uniform"
    motion_clip: float = 0.1
    motion_axis_weights: tuple[float, ...] | None = None
    motion_floor: float | None = None
    make_kwargs: dict[str, Any] = field(default_factory=dict)
    reward_threshold: float | None = None
    device: str = "auto"
    collector: str = "single"
    num_workers: int = 1
    num_envs: int = 1
    ray_address: str | None = None

    def __post_init__(self) -> None:
        self.hidden = tuple(self.hidden)
        types = {f.name: f.type for f in fields(self)}
        for f in fields(self):
            value = getattr(self, f.name)
            want = types[f.name]
            if want == "int" and (isinstance(value, bool) or not isinstance(value, int)):
                raise TypeError(f"DDPGConfig.{f.name} must be an int, got {value!r}")
            if want == "float" and (isinstance(value, bool) or not isinstance(value, (int, float))):
                raise TypeError(f"DDPGConfig.{f.name} must be a number, got {value!r}")
            if want == "str" and not isinstance(value, str):
                raise TypeError(f"DDPGConfig.{f.name} must be a str, got {value!r}")
        import math

        for name in ("actor_lr", "critic_lr"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"DDPGConfig.{name} must be a finite number > 0, got {getattr(self, name)!r}")
        for name in ("noise_sigma", "action_l2", "bc_coef", "bc_final", "anchor_coef"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"DDPGConfig.{name} must be a finite number >= 0, got {getattr(self, name)!r}")
        if not 0.0 <= self.random_eps <= 1.0:
            raise ValueError(f"DDPGConfig.random_eps must be in [0, 1], got {self.random_eps!r}")
        if self.random_eps_final is not None:
            if isinstance(self.random_eps_final, bool) or not isinstance(self.random_eps_final, (int, float)) \
                    or not 0.0 <= self.random_eps_final <= 1.0:
                raise ValueError(f"DDPGConfig.random_eps_final must be None or in [0, 1], got {self.random_eps_final!r}")
            if self.random_eps_frames < 1:
                raise ValueError(f"DDPGConfig.random_eps_final ({self.random_eps_final!r}) needs random_eps_frames "
                                 f">= 1, got {self.random_eps_frames!r}")
        elif self.random_eps_frames:
            raise ValueError(f"DDPGConfig.random_eps_frames ({self.random_eps_frames!r}) needs random_eps_final, "
                             "got None")
        for name in ("q_filter", "fused_adam", "critic_layer_norm"):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"DDPGConfig.{name} must be a bool, got {getattr(self, name)!r}")
        if not isinstance(self.make_kwargs, dict):
            raise TypeError(f"DDPGConfig.make_kwargs must be a dict, got {self.make_kwargs!r}")
        if self.reward_threshold is not None:
            if isinstance(self.reward_threshold, bool) or not isinstance(self.reward_threshold, (int, float)) \
                    or not self.reward_threshold > 0:
                raise ValueError(f"DDPGConfig.reward_threshold must be None or a radius > 0 (m), "
                                 f"got {self.reward_threshold!r}")
            if "distance_threshold" in self.make_kwargs:
                raise ValueError("DDPGConfig.reward_threshold and make_kwargs['distance_threshold'] both set the "
                                 "success radius: give one (reward_threshold for training only, make_kwargs for "
                                 "training and evaluation)")
        for name in ("seed", "eval_seed"):
            if getattr(self, name) < 0:
                raise ValueError(f"DDPGConfig.{name} must be >= 0, got {getattr(self, name)!r}")
        positive = ("total_frames", "episodes_per_cycle", "updates_per_cycle", "batch_size", "buffer_size",
                    "eval_every", "eval_episodes", "bc_steps", "n_steps", "policy_delay", "random_repeat",
                    "num_critics")
        for name in positive:
            if getattr(self, name) < 1:
                raise ValueError(f"DDPGConfig.{name} must be >= 1, got {getattr(self, name)!r}")
        for name in ("checkpoint_every", "demo_batch_size", "pretrain_updates",
                     "actor_frozen_frames", "normalizer_frozen_frames", "n_steps_frames", "random_eps_frames"):
            if getattr(self, name) < 0:
                raise ValueError(f"DDPGConfig.{name} must be >= 0, got {getattr(self, name)!r}")
        for name in ("her_ratio", "polyak"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"DDPGConfig.{name} must be in [0, 1], got {getattr(self, name)!r}")
        if self.demo_her_ratio is not None and (isinstance(self.demo_her_ratio, bool)
                                                 or not isinstance(self.demo_her_ratio, (int, float))
                                                 or not 0.0 <= self.demo_her_ratio <= 1.0):
            raise ValueError(f"DDPGConfig.demo_her_ratio must be None or in [0, 1], got {self.demo_her_ratio!r}")
        if not 0.0 <= self.gamma < 1.0:
            raise ValueError(f"DDPGConfig.gamma must be in [0, 1), got {self.gamma!r}")
        if self.batch_size > self.buffer_size:
            raise ValueError(f"DDPGConfig.batch_size ({self.batch_size}) must not exceed buffer_size ({self.buffer_size})")
        if self.pretrain_actor not in ("ddpg_bc", "bc"):
            raise ValueError(f"DDPGConfig.pretrain_actor must be 'ddpg_bc' or 'bc', got {self.pretrain_actor!r}")
        if self.n_steps_frames and self.n_steps == 1:
            raise ValueError(f"DDPGConfig.n_steps_frames ({self.n_steps_frames}) needs n_steps > 1, got n_steps=1")
        if self.replay_priority not in ("uniform", "goal_motion"):
            raise ValueError(f"DDPGConfig.replay_priority must be 'uniform' or 'goal_motion', got {self.replay_priority!r}")
        if not (math.isfinite(self.motion_clip) and self.motion_clip > 0):
            raise ValueError(f"DDPGConfig.motion_clip must be a finite number > 0, got {self.motion_clip!r}")
        if self.motion_axis_weights is not None:
            from tbc.replay_priority import _check_axis_weights

            try:
                self.motion_axis_weights = _check_axis_weights(self.motion_axis_weights)
            except (TypeError, ValueError) as err:
                raise type(err)(f"DDPGConfig.motion_axis_weights: {err}") from None
            if self.replay_priority != "goal_motion":
                raise ValueError(f"DDPGConfig.motion_axis_weights ({self.motion_axis_weights!r}) needs "
                                 f"replay_priority='goal_motion', got {self.replay_priority!r}")
        if self.motion_floor is not None:
            if isinstance(self.motion_floor, bool) or not isinstance(self.motion_floor, (int, float)) \
                    or not (math.isfinite(self.motion_floor) and self.motion_floor > 0):
                raise ValueError(f"DDPGConfig.motion_floor must be None or a finite number > 0, got {self.motion_floor!r}")
            if self.replay_priority != "goal_motion":
                raise ValueError(f"DDPGConfig.motion_floor ({self.motion_floor!r}) needs "
                                 f"replay_priority='goal_motion', got {self.replay_priority!r}")
        if self.bc_schedule not in ("constant", "linear", "exponential"):
            raise ValueError(f"DDPGConfig.bc_schedule must be 'constant', 'linear' or 'exponential', got {self.bc_schedule!r}")
        if not _DEVICE.fullmatch(self.device):
            raise ValueError(f"DDPGConfig.device must be 'auto', 'cpu', 'cuda' or 'cuda:N', got {self.device!r}")
        if self.collector not in _BACKENDS:
            raise ValueError(f"DDPGConfig.collector must be one of {_BACKENDS}, got {self.collector!r}")
        if self.num_workers < 1:
            raise ValueError(f"DDPGConfig.num_workers must be >= 1, got {self.num_workers!r}")
        if self.collector == "single" and self.num_workers != 1:
            raise ValueError(f"DDPGConfig.collector 'single' runs one worker, got num_workers={self.num_workers}; "
                             "use collector='multisync' or 'ray'")
        if self.num_envs < 1:
            raise ValueError(f"DDPGConfig.num_envs must be >= 1, got {self.num_envs!r}")
        if self.num_envs > 1 and self.collector == "ray":
            raise ValueError("DDPGConfig.num_envs > 1 is for the local collectors, not collector='ray'")
        if self.episodes_per_cycle % (self.num_workers * self.num_envs):
            of = (f"num_workers ({self.num_workers})" if self.num_envs == 1
                  else f"num_workers * num_envs ({self.num_workers} * {self.num_envs})")
            raise ValueError(f"DDPGConfig.episodes_per_cycle ({self.episodes_per_cycle}) must be a multiple of "
                             f"{of}: each env collects whole episodes")
        if self.ray_address is not None and (self.collector != "ray" or not isinstance(self.ray_address, str)):
            raise ValueError(f"DDPGConfig.ray_address must be a str and needs collector='ray', got "
                             f"{self.ray_address!r} with collector={self.collector!r}")
        import gymnasium as gym

        import tbc.envs  # noqa: F401  (registration)

        if self.env_id not in gym.registry:
            raise ValueError(f"unknown env id {self.env_id!r}; valid tbc ids: {list(tbc.envs.ENV_IDS)}")
        if not all(isinstance(h, int) and h > 0 for h in self.hidden):
            raise ValueError(f"DDPGConfig.hidden must be positive ints, got {self.hidden!r}")

    @property
    def train_make_kwargs(self) -> dict[str, Any]:
        """The env keyword arguments of the collection envs: ``make_kwargs`` with ``reward_threshold``.

        Example:
            >>> from tbc.training import DDPGConfig
            >>> DDPGConfig("tbc/FetchPush-v0", reward_threshold=0.03).train_make_kwargs
            {'distance_threshold': 0.03}
        """
        if self.reward_threshold is None:
            return dict(self.make_kwargs)
        return {**self.make_kwargs, "distance_threshold": float(self.reward_threshold)}

    def random_eps_at(self, frames: int) -> float:
        """The share of random actions for collection after ``frames`` online env steps.

        Example:
            >>> from tbc.training import DDPGConfig
            >>> cfg = DDPGConfig("tbc/FetchPush-v0", random_eps=0.3, random_eps_final=0.1, random_eps_frames=100)
            >>> [round(cfg.random_eps_at(f), 3) for f in (0, 50, 100, 500)]
            [0.3, 0.2, 0.1, 0.1]
        """
        if self.random_eps_final is None:
            return self.random_eps
        share = min(max(frames, 0) / self.random_eps_frames, 1.0)
        return self.random_eps + share * (self.random_eps_final - self.random_eps)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DDPGConfig:
        """Build from a dict; unknown keys raise ``ValueError`` naming them.

        A saved config of an earlier version may hold a removed option (:data:`REMOVED_OPTIONS`): at its "off"
        value it is dropped (the run is the same without it), at any other value the config is refused, since
        this version cannot run it.

        Example:
            >>> from tbc.training import DDPGConfig
            >>> DDPGConfig.from_dict({"env_id": "tbc/FetchPush-v0", "guide_cycles": 0}).env_id
            'tbc/FetchPush-v0'
            >>> DDPGConfig.from_dict({"env_id": "tbc/FetchPush-v0", "guide_cycles": 200})
            Traceback (most recent call last):
            ...
            ValueError: DDPGConfig option 'guide_cycles' was removed (session 35, measured and not kept); this config sets it to 200
        """
        data = dict(data)
        for name, off in REMOVED_OPTIONS.items():
            if name in data:
                value = data.pop(name)
                if value != off:
                    raise ValueError(f"DDPGConfig option {name!r} was removed (session 35, measured and not kept); "
                                     f"this config sets it to {value!r}")
        known = sorted(f.name for f in fields(cls))
        unknown = sorted(set(data) - set(known))
        if unknown:
            raise ValueError(f"unknown DDPGConfig fields {unknown}; known: {known}")
        return cls(**data)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict."""
        d = dataclasses.asdict(self)
        d["hidden"] = list(self.hidden)
        if self.motion_axis_weights is not None:
            d["motion_axis_weights"] = list(self.motion_axis_weights)
        return d
