"""`train_ppo`: the thesis' second baseline, PPO with the shaped ("stepped") Pick & Place reward.

TorchRL parts throughout: a ``SerialEnv`` of ``num_envs`` copies of the env collected by TorchRL's
``Collector``, :class:`~torchrl.objectives.value.GAE` advantages and :class:`~torchrl.objectives.ClipPPOLoss`.
One iteration = collect ``num_envs x steps_per_env`` steps (whole episodes: every sub-env is reset
and seeded at the start of each iteration), compute GAE, run ``epochs`` passes of shuffled minibatches,
then update the observation/goal normalisers (after the epochs, so that the log-probabilities stored at
collection time stay those of the policy being updated). Evaluation is deterministic on fixed seeds with
success at the last step, exactly as for DDPG. Checkpoints (networks, normalisers, optimiser, RNG,
curve) are written atomically; a killed run resumes exactly.

Example:
    >>> from tbc.training.ppo import PPOConfig
    >>> PPOConfig(total_frames=4000).frames_per_batch
    2000
"""

from __future__ import annotations

import dataclasses
import json
import math
import random
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from tbc._version import __version__
from tbc.models.safe_io import atomic_save
from tbc.training._run_io import atomic_write_text, plot_curve, rng_state, same_config, set_rng_state
from tbc.training.ddpg import TrainResult
from tbc.training.evaluate import evaluate_policy

__all__ = ["PPOConfig", "train_ppo"]

CHECKPOINT_FORMAT = "tbc.PPOCheckpoint"
CHECKPOINT_VERSION = 1


@dataclass
class PPOConfig:
    """Configuration of :func:`train_ppo` (defaults: common continuous-control PPO settings, 8 envs).

    Args:
        env_id: Registered env id.
        seed: Seed of networks, sampling and env resets.
        total_frames: Env steps of training.
        num_envs: Envs stepped side by side (one ``SerialEnv`` in this process).
        steps_per_env: Steps per env and iteration; a multiple of the episode length (whole episodes).
        epochs: Passes over each batch.
        minibatch_size: Transitions per gradient step.
        gamma: Discount.
        lmbda: GAE lambda.
        clip_epsilon: PPO ratio clip.
        entropy_coef: Weight of the entropy bonus.
        critic_coef: Weight of the value loss.
        lr: Adam learning rate (policy and value).
        max_grad_norm: Gradient-norm clip.
        reward_scale: Rewards are multiplied by this before GAE (the stepped reward pays up to 13 a step).
        hidden: Hidden widths of policy and value networks.
        init_scale: Initial pre-tanh policy standard deviation.
        eval_every: Env steps between evaluations.
        eval_episodes: Fixed evaluation episodes (seeds ``eval_seed ...``).
        eval_seed: First evaluation seed.
        checkpoint_every: Env steps between checkpoints (0: only at the end).
        make_kwargs: Env keyword arguments; ``reward_type`` defaults to ``"stepped"``.

    Example:
        >>> from tbc.training.ppo import PPOConfig
        >>> PPOConfig.from_dict({"steps_per_env": 60})
        Traceback (most recent call last):
        ...
        ValueError: PPOConfig.steps_per_env (60) must be a multiple of the episode length 50 of tbc/FetchPickAndPlace-v0
    """

    env_id: str = "tbc/FetchPickAndPlace-v0"
    seed: int = 0
    total_frames: int = 1_000_000
    num_envs: int = 8
    steps_per_env: int = 250
    epochs: int = 10
    minibatch_size: int = 250
    gamma: float = 0.98
    lmbda: float = 0.95
    clip_epsilon: float = 0.2
    entropy_coef: float = 1e-3
    critic_coef: float = 0.5
    lr: float = 3e-4
    max_grad_norm: float = 0.5
    reward_scale: float = 0.01
    hidden: tuple[int, ...] = (256, 256)
    init_scale: float = 0.5
    eval_every: int = 20_000
    eval_episodes: int = 100
    eval_seed: int = 1_000_000
    checkpoint_every: int = 0
    make_kwargs: dict[str, Any] = field(default_factory=lambda: {"reward_type": "stepped"})

    def __post_init__(self) -> None:
        self.hidden = tuple(self.hidden)
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type == "int" and (isinstance(value, bool) or not isinstance(value, int)):
                raise TypeError(f"PPOConfig.{f.name} must be an int, got {value!r}")
            if f.type == "float" and (isinstance(value, bool) or not isinstance(value, (int, float))
                                      or not math.isfinite(value)):
                raise TypeError(f"PPOConfig.{f.name} must be a finite number, got {value!r}")
        for name in ("total_frames", "num_envs", "steps_per_env", "epochs", "minibatch_size", "eval_every",
                     "eval_episodes"):
            if getattr(self, name) < 1:
                raise ValueError(f"PPOConfig.{name} must be >= 1, got {getattr(self, name)!r}")
        for name in ("seed", "eval_seed", "checkpoint_every"):
            if getattr(self, name) < 0:
                raise ValueError(f"PPOConfig.{name} must be >= 0, got {getattr(self, name)!r}")
        for name in ("lr", "max_grad_norm", "reward_scale", "init_scale", "clip_epsilon"):
            if not getattr(self, name) > 0:
                raise ValueError(f"PPOConfig.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("entropy_coef", "critic_coef"):
            if getattr(self, name) < 0:
                raise ValueError(f"PPOConfig.{name} must be >= 0, got {getattr(self, name)!r}")
        for name in ("gamma", "lmbda"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"PPOConfig.{name} must be in [0, 1], got {getattr(self, name)!r}")
        if not all(isinstance(h, int) and not isinstance(h, bool) and h > 0 for h in self.hidden):
            raise ValueError(f"PPOConfig.hidden must be positive ints, got {self.hidden!r}")
        if not isinstance(self.make_kwargs, dict):
            raise TypeError(f"PPOConfig.make_kwargs must be a dict, got {self.make_kwargs!r}")
        if self.minibatch_size > self.frames_per_batch:
            raise ValueError(f"PPOConfig.minibatch_size ({self.minibatch_size}) must not exceed the batch "
                             f"num_envs * steps_per_env ({self.frames_per_batch})")
        import gymnasium as gym

        import tbc.envs  # noqa: F401  (registration)

        if self.env_id not in gym.registry:
            raise ValueError(f"unknown env id {self.env_id!r}; valid tbc ids: {list(tbc.envs.ENV_IDS)}")
        episode = gym.registry[self.env_id].max_episode_steps
        if episode and self.steps_per_env % episode:
            raise ValueError(f"PPOConfig.steps_per_env ({self.steps_per_env}) must be a multiple of the episode "
                             f"length {episode} of {self.env_id}")

    @property
    def frames_per_batch(self) -> int:
        """Env steps per iteration (``num_envs * steps_per_env``)."""
        return self.num_envs * self.steps_per_env

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PPOConfig:
        """Build from a dict; unknown keys raise ``ValueError`` naming them."""
        known = sorted(f.name for f in fields(cls))
        unknown = sorted(set(data) - set(known))
        if unknown:
            raise ValueError(f"unknown PPOConfig fields {unknown}; known: {known}")
        return cls(**data)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict."""
        d = dataclasses.asdict(self)
        d["hidden"] = list(self.hidden)
        return d


def _seed_all(seed: int) -> None:
    torch.manual_seed(seed)
    np.random.seed(seed)
    random.seed(seed)


def train_ppo(config: PPOConfig | dict[str, Any], out_dir: str | Path, *, progress: bool = True,
              extend: bool = False) -> TrainResult:
    """Train PPO and write logs, checkpoints and a success curve to ``out_dir``.

    Resumes from ``out_dir/checkpoint.pt`` when it exists (same config required).

    Args:
        config: A :class:`PPOConfig` or its dict form.
        out_dir: Output folder (``metrics.csv`` via TorchRL's CSV logger, ``curve.json``, ``curve.png``,
            ``checkpoint.pt``, ``config.json``).
        progress: Show a tqdm bar.
        extend: Continue a run whose config differs only by a smaller ``total_frames``.

    Returns:
        A :class:`~tbc.training.TrainResult` (its ``extra`` holds the mean training return per iteration).

    Example:
        >>> import tempfile
        >>> from tbc.training.ppo import PPOConfig, train_ppo
        >>> cfg = PPOConfig(total_frames=800, num_envs=2, steps_per_env=50, epochs=1, minibatch_size=100,
        ...                 eval_every=800, eval_episodes=2)
        >>> result = train_ppo(cfg, tempfile.mkdtemp(), progress=False)
        >>> result.frames, len(result.curve)
        (800, 2)
    """
    import gymnasium as gym
    from torchrl.collectors import Collector
    from torchrl.envs import SerialEnv
    from torchrl.envs.utils import ExplorationType
    from torchrl.objectives import ClipPPOLoss
    from torchrl.objectives.value import GAE
    from torchrl.record.loggers.csv import CSVLogger

    from tbc.collectors import EnvFactory
    from tbc.modules import make_ppo_actor_critic

    cfg = config if isinstance(config, PPOConfig) else PPOConfig.from_dict(config)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path, cfg_path = out / "checkpoint.pt", out / "config.json"
    if cfg_path.exists():
        try:
            saved = json.loads(cfg_path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise ValueError(f"{cfg_path}: unreadable run config ({err})") from err
        if not same_config(PPOConfig, saved, cfg, extend=extend):
            raise ValueError(f"{out} holds a run with a different config; use another out_dir")
    atomic_write_text(json.dumps(cfg.to_dict(), indent=2), cfg_path)

    _seed_all(cfg.seed)
    factory = EnvFactory(cfg.env_id, threads=None, **cfg.make_kwargs)
    env = SerialEnv(cfg.num_envs, factory)
    ac = make_ppo_actor_critic(env.observation_spec["observation"].shape[-1],
                               env.observation_spec["desired_goal"].shape[-1], env.action_spec.shape[-1],
                               hidden=cfg.hidden, init_scale=cfg.init_scale)
    loss = ClipPPOLoss(ac.actor, ac.value, clip_epsilon=cfg.clip_epsilon, entropy_bonus=cfg.entropy_coef > 0,
                       entropy_coeff=cfg.entropy_coef, critic_coeff=cfg.critic_coef, loss_critic_type="l2",
                       normalize_advantage=True)
    loss.make_value_estimator(GAE, gamma=cfg.gamma, lmbda=cfg.lmbda, value_network=ac.value)
    optim = torch.optim.Adam(loss.parameters(), lr=cfg.lr)
    collector = Collector(env, ac.actor, frames_per_batch=cfg.frames_per_batch, total_frames=-1,
                          reset_at_each_iter=True, exploration_type=ExplorationType.RANDOM,
                          auto_register_policy_transforms=False)
    _seed_all(cfg.seed)
    frames, iteration, curve, next_eval, returns = 0, 0, [], 0, []
    timings = {"collect": 0.0, "update": 0.0, "evaluate": 0.0}

    def save() -> None:
        atomic_save({"format": CHECKPOINT_FORMAT, "format_version": CHECKPOINT_VERSION, "tbc_version": __version__,
                     "config": cfg.to_dict(), "loss": loss.state_dict(), "optim": optim.state_dict(),
                     "frames": frames, "iteration": iteration, "curve": curve, "timings": timings,
                     "next_eval": next_eval, "returns": returns, "rng": rng_state()}, ckpt_path)

    if ckpt_path.exists():
        try:
            state = torch.load(ckpt_path, weights_only=False)
        except Exception as err:  # noqa: BLE001 - name the file
            raise ValueError(f"{ckpt_path}: unreadable checkpoint ({err})") from err
        if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(f"{ckpt_path}: not a tbc PPO checkpoint")
        if not same_config(PPOConfig, state["config"], cfg, extend=extend):
            raise ValueError(f"{ckpt_path}: checkpoint of a different config")
        loss.load_state_dict(state["loss"])
        optim.load_state_dict(state["optim"])
        frames, iteration, curve, next_eval = state["frames"], state["iteration"], state["curve"], state["next_eval"]
        timings, returns = state["timings"], state["returns"]
        set_rng_state(state["rng"])

    logger = CSVLogger(exp_name="ppo", log_dir=str(out))
    eval_env = gym.make(cfg.env_id)
    bar = tqdm(total=cfg.total_frames, initial=frames, desc=f"PPO {cfg.env_id}", disable=not progress, unit="step")
    it = iter(collector)
    next_ckpt = (frames // cfg.checkpoint_every + 1) * cfg.checkpoint_every if cfg.checkpoint_every else None
    try:
        while True:
            if frames >= next_eval:
                t0 = time.perf_counter()
                ev = evaluate_policy(ac.actor, cfg.env_id, episodes=cfg.eval_episodes, seed=cfg.eval_seed,
                                     env=eval_env)
                timings["evaluate"] += time.perf_counter() - t0
                curve.append([frames, ev["success"]])
                logger.log_scalar("eval/success", ev["success"], step=frames)
                logger.log_scalar("eval/min_grip_object_distance", ev["min_grip_object_distance"], step=frames)
                bar.set_postfix(success=f"{ev['success']:.2f}")
                atomic_write_text(json.dumps({"curve": curve, "timings": timings, "frames": frames,
                                              "finished": False}, indent=2), out / "curve.json")
                next_eval += cfg.eval_every
            if frames >= cfg.total_frames:
                break
            t0 = time.perf_counter()
            collector.set_seed(cfg.seed * 1_000_003 + iteration)
            batch = next(it)
            timings["collect"] += time.perf_counter() - t0
            t0 = time.perf_counter()
            episode_return = float(batch["next", "reward"].sum() / (batch.numel() / eval_env.spec.max_episode_steps))
            batch["next", "reward"] = batch["next", "reward"] * cfg.reward_scale
            with torch.no_grad():
                loss.value_estimator(batch)
            flat = batch.reshape(-1)
            stats = None
            for _ in range(cfg.epochs):
                for idx in torch.randperm(flat.numel()).split(cfg.minibatch_size):
                    stats = loss(flat[idx])
                    total = stats["loss_objective"] + stats["loss_critic"] + stats.get("loss_entropy", 0.0)
                    optim.zero_grad(set_to_none=True)
                    total.backward()
                    torch.nn.utils.clip_grad_norm_(loss.parameters(), cfg.max_grad_norm)
                    optim.step()
            ac.update_normalizers(batch)
            timings["update"] += time.perf_counter() - t0
            frames += batch.numel()
            iteration += 1
            returns.append([frames, episode_return])
            bar.update(batch.numel())
            logger.log_scalar("train/episode_return", episode_return, step=frames)
            for key in ("loss_objective", "loss_critic", "loss_entropy", "entropy", "kl_approx", "clip_fraction"):
                if stats is not None and key in stats.keys():
                    logger.log_scalar(f"train/{key}", float(stats[key].detach()), step=frames)
            if next_ckpt is not None and frames >= next_ckpt:
                save()
                next_ckpt += cfg.checkpoint_every
    finally:
        bar.close()
        collector.shutdown()
    save()
    atomic_write_text(json.dumps({"curve": curve, "returns": returns, "timings": timings, "frames": frames,
                                  "finished": True}, indent=2), out / "curve.json")
    plot_curve(curve, out / "curve.png", title=f"PPO {cfg.env_id}")
    return TrainResult(curve=curve, frames=frames, timings=timings, actor=ac.actor, out_dir=out,
                       extra={"returns": returns})
