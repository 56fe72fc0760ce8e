"""`train_ddpg`: DDPG + HER (+ behaviour cloning from a demo buffer) with TorchRL parts.

One cycle = collect ``episodes_per_cycle`` whole episodes with a TorchRL ``Collector`` (exploration
policy: actor + Gaussian/epsilon-random noise), write them episode by episode into a HER buffer, update
the normalisers, run ``updates_per_cycle`` updates of :class:`~tbc.objectives.DDPGBCLoss`, then one
``SoftUpdate`` of the targets. Every ``eval_every`` frames the deterministic actor is evaluated on fixed
seeds. Checkpoints hold networks, targets, normalisers, optimisers, replay buffers, RNG states and the
curve, written atomically, so a killed run resumes exactly.

Collection runs on CPU through :func:`tbc.collectors.make_collector` (``config.collector``: one process,
local worker processes or Ray actors, ``config.num_workers`` of them); the learner (networks, optimisers,
replay storage, losses) runs on ``config.device`` and pushes its weights to the collector after every
update phase with TorchRL's weight-sync schemes.
"""

from __future__ import annotations

import json
import random
import time
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from tbc._version import __version__
from tbc.models.safe_io import atomic_save
from tbc.training._run_io import atomic_write_text as _atomic_write_text
from tbc.training._run_io import plot_curve as _plot_curve
from tbc.training._run_io import rng_state as _rng_state
from tbc.training._run_io import same_config
from tbc.training._run_io import set_rng_state as _set_rng_state
from tbc.training.config import DDPGConfig
from tbc.training.evaluate import evaluate_policy

__all__ = ["TRANSITION_KEYS", "TrainResult", "load_policy", "train_ddpg"]

# What the agent and demo buffers store: what the loss and HER relabelling read, nothing more.
TRANSITION_KEYS = (
    "observation", "desired_goal", "achieved_goal", "action",
    ("next", "observation"), ("next", "desired_goal"), ("next", "achieved_goal"), ("next", "reward"),
    ("next", "done"), ("next", "terminated"), ("next", "truncated"),
)


@dataclass
class TrainResult:
    """What :func:`train_ddpg` returns.

    Attributes:
        curve: ``[[env_steps, success], ...]`` of the evaluations.
        frames: Env steps done (including any counted demo steps).
        timings: Seconds spent collecting, updating and evaluating.
        actor: The trained actor (TensorDict module).
        out_dir: Where logs, checkpoints and plots are.
    """

    curve: list[list[float]]
    frames: int
    timings: dict[str, float]
    actor: Any = None
    out_dir: Path | None = None
    extra: dict[str, Any] = field(default_factory=dict)


CHECKPOINT_FORMAT = "tbc.DDPGCheckpoint"
CHECKPOINT_VERSION = 1
_CHECKPOINT_KEYS = ("config", "loss", "optim_actor", "optim_critic", "buffer", "frames", "cycle", "curve",
                    "timings", "next_eval", "rng")


def _check_checkpoint(state: Any, path: Path) -> None:
    from tbc._version import __version__

    if not isinstance(state, dict):
        raise ValueError(f"{path}: not a tbc DDPG checkpoint (a {type(state).__name__})")
    version = state.get("format_version", 1)  # checkpoints before the field existed are version 1
    if not isinstance(version, int) or version > CHECKPOINT_VERSION:
        raise ValueError(f"{path}: checkpoint format version {version!r} is not supported (this tbc "
                         f"{__version__} reads <= {CHECKPOINT_VERSION}); written by tbc {state.get('tbc_version')!r}")
    missing = [k for k in _CHECKPOINT_KEYS if k not in state]
    if missing:
        raise ValueError(f"{path}: incomplete checkpoint: missing {missing}")


def _same_config(saved: dict[str, Any], cfg: DDPGConfig, *, extend: bool = False) -> bool:
    """Whether a saved config dict is ``cfg`` (see :func:`tbc.training._run_io.same_config`)."""
    return same_config(DDPGConfig, saved, cfg, extend=extend)


def _build(cfg: DDPGConfig, env, device: torch.device | None = None):
    from torchrl.objectives import SoftUpdate

    from tbc.modules import make_ddpg_actor_critic
    from tbc.objectives import BCWeightSchedule, DDPGBCLoss
    from tbc.replay import make_her_buffer

    obs_dim = env.observation_spec["observation"].shape[-1]
    goal_dim = env.observation_spec["desired_goal"].shape[-1]
    act_dim = env.action_spec.shape[-1]
    if cfg.motion_axis_weights is not None and len(cfg.motion_axis_weights) != goal_dim:
        raise ValueError(f"DDPGConfig.motion_axis_weights has {len(cfg.motion_axis_weights)} entries, "
                         f"{cfg.env_id}'s goal {goal_dim} components")
    ac = make_ddpg_actor_critic(obs_dim, goal_dim, act_dim, hidden=cfg.hidden,
                                critic_layer_norm=cfg.critic_layer_norm, num_critics=cfg.num_critics,
                                noise_sigma=cfg.noise_sigma, random_eps=cfg.random_eps,
                                random_repeat=cfg.random_repeat)
    device = torch.device("cpu") if device is None else device
    ac.actor.to(device)  # the learner's networks (and their shared normalisers) live on the learner device
    ac.critic.to(device)
    buffer = make_her_buffer(env.reward_fn, cfg.buffer_size, cfg.batch_size, her_ratio=cfg.her_ratio,
                             device=device, n_steps=cfg.n_steps, gamma=cfg.gamma,
                             priority=cfg.replay_priority, motion_clip=cfg.motion_clip,
                             motion_axis_weights=cfg.motion_axis_weights, motion_floor=cfg.motion_floor)
    schedule = BCWeightSchedule(cfg.bc_coef, cfg.bc_final if cfg.bc_schedule != "constant" else cfg.bc_coef,
                                kind=cfg.bc_schedule, num_steps=cfg.bc_steps) if cfg.bc_schedule != "exponential" \
        else BCWeightSchedule(cfg.bc_coef, cfg.bc_final, kind="exponential", num_steps=cfg.bc_steps)
    loss = DDPGBCLoss(ac.actor, ac.critic, gamma=cfg.gamma, action_l2_coef=cfg.action_l2,
                      bc_coef=schedule, q_filter=cfg.q_filter, anchor_coef=cfg.anchor_coef)
    updater = SoftUpdate(loss, eps=cfg.polyak)
    fused = {"fused": True} if cfg.fused_adam else {}
    optim_actor = torch.optim.Adam(loss.actor_network_params.values(True, True), lr=cfg.actor_lr, **fused)
    optim_critic = torch.optim.Adam(loss.value_network_params.values(True, True), lr=cfg.critic_lr, **fused)
    return ac, buffer, loss, updater, optim_actor, optim_critic



def train_ddpg(
    config: DDPGConfig | dict[str, Any],
    out_dir: str | Path,
    *,
    demo_buffer: Any = None,
    demo_frames: int = 0,
    progress: bool = True,
    extend: bool = False,
    stop_at_success: float | None = None,
) -> TrainResult:
    """Train DDPG + HER (+ BC on ``demo_buffer``) and write logs, checkpoints and a curve to ``out_dir``.

    Resumes from ``out_dir/checkpoint.pt`` when it exists (same config required).

    Args:
        config: A :class:`DDPGConfig` or its dict form.
        out_dir: Output folder (``metrics.csv`` via TorchRL's CSV logger, ``curve.json``, ``curve.png``,
            ``checkpoint.pt``, ``config.json``).
        demo_buffer: A HER replay buffer of demonstrations; with ``config.demo_batch_size > 0`` each update
            mixes that many demo rows (``is_demo``) into the batch.
        demo_frames: Env steps spent producing the demos; the curve's x axis starts there.
        progress: Show a tqdm bar.
        extend: Continue a run in ``out_dir`` whose config differs only by a smaller ``total_frames`` (a
            finished run trained further; every other field, the BC schedule included, must match).
        stop_at_success: Stop (checkpointed, ``finished: false`` in ``curve.json``, ``stopped_at_success`` set)
            after the first evaluation whose success reaches this value, before ``total_frames``; the run
            resumes from there like any interrupted run. Not part of the config: it decides when to stop,
            not what is trained, so a run stopped this way and resumed without it is the same run (resumed
            with it, the run goes on to the next evaluation at or above the level).

    Returns:
        A :class:`TrainResult`.

    Example:
        >>> import tempfile
        >>> from tbc.training import DDPGConfig, train_ddpg
        >>> cfg = DDPGConfig("tbc/FetchReachless-v0")
        Traceback (most recent call last):
        ...
        ValueError: unknown env id 'tbc/FetchReachless-v0'; ...
    """
    from torchrl.envs.utils import ExplorationType
    from torchrl.record.loggers.csv import CSVLogger

    from tbc.collectors import (
        EnvFactory,
        collection_policy,
        make_collector,
        resolve_device,
        sync_policy_weights,
    )
    from tbc.envs import make_env
    from tbc.replay import EpisodeWriter, sample_with_demos

    cfg = config if isinstance(config, DDPGConfig) else DDPGConfig.from_dict(config)
    if stop_at_success is not None and (isinstance(stop_at_success, bool) or not isinstance(stop_at_success, (int, float))
                                        or not 0.0 < stop_at_success <= 1.0):
        raise ValueError(f"stop_at_success must be a success rate in (0, 1] or None, got {stop_at_success!r}")
    if (cfg.demo_batch_size or cfg.pretrain_updates) and demo_buffer is None:
        raise ValueError("DDPGConfig.demo_batch_size > 0 or pretrain_updates > 0 needs a demo_buffer")
    device = resolve_device(cfg.device)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path = out / "checkpoint.pt"
    cfg_path = out / "config.json"
    if cfg_path.exists():
        try:
            saved_cfg = json.loads(cfg_path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise ValueError(f"{cfg_path}: unreadable run config ({err})") from err
        if not _same_config(saved_cfg, cfg, extend=extend):
            raise ValueError(f"{out} holds a run with a different config; use another out_dir")
    _atomic_write_text(json.dumps(cfg.to_dict(), indent=2), cfg_path)

    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    random.seed(cfg.seed)
    env = make_env(cfg.env_id, **cfg.train_make_kwargs)  # the training reward (evaluation: make_kwargs)
    steps_per_episode = int(env.transform[-1].max_steps)
    frames_per_cycle = cfg.episodes_per_cycle * steps_per_episode
    ac, buffer, loss, updater, optim_actor, optim_critic = _build(cfg, env, device)
    # rows = workers, each holding whole episodes; Ray actors' trajectory ids collide, so group by row
    writer = EpisodeWriter(buffer, traj_key=None)

    def save() -> None:
        atomic_save({"format": CHECKPOINT_FORMAT, "format_version": CHECKPOINT_VERSION, "tbc_version": __version__,
                      "config": cfg.to_dict(), "loss": loss.state_dict(), "optim_actor": optim_actor.state_dict(),
                      "optim_critic": optim_critic.state_dict(), "buffer": buffer.state_dict(), "frames": frames,
                      "cycle": cycle, "curve": curve, "timings": timings, "next_eval": next_eval,
                      "rng": _rng_state()}, ckpt_path)

    collect_policy = collection_policy(ac.exploration_policy, device)  # collection runs on CPU
    collector = make_collector(
        EnvFactory(cfg.env_id, threads=None if cfg.collector == "single" else 1, num_envs=cfg.num_envs,
                   **cfg.train_make_kwargs),
        collect_policy, frames_per_batch=frames_per_cycle, total_frames=-1, backend=cfg.collector,
        num_workers=cfg.num_workers, ray_address=cfg.ray_address, reset_at_each_iter=True,
        exploration_type=ExplorationType.RANDOM, auto_register_policy_transforms=False)
    # seed (or restore) the RNGs only after the collector exists: building it draws random numbers
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    random.seed(cfg.seed)
    frames, cycle, curve, next_eval = 0, 0, [], 0
    timings = {"collect": 0.0, "update": 0.0, "evaluate": 0.0}
    resumed = ckpt_path.exists()
    if resumed:
        try:
            state = torch.load(ckpt_path, weights_only=False, map_location=device)
        except Exception as err:  # noqa: BLE001 - name the file
            raise ValueError(f"{ckpt_path}: unreadable checkpoint ({err})") from err
        _check_checkpoint(state, ckpt_path)
        if not _same_config(state.get("config") or {}, cfg, extend=extend):
            raise ValueError(f"{ckpt_path}: checkpoint of a different config")
        loss.load_state_dict(state["loss"])
        optim_actor.load_state_dict(state["optim_actor"])
        optim_critic.load_state_dict(state["optim_critic"])
        buffer.load_state_dict(state["buffer"])
        frames, cycle, curve, timings = state["frames"], state["cycle"], state["curve"], state["timings"]
        next_eval = state["next_eval"]
        _set_rng_state(state["rng"])

    if not resumed and cfg.pretrain_updates:  # a checkpoint (even one at frame 0, stop_at_success) is pre-trained
        ac.update_normalizers(demo_buffer[:])  # statistics of the demonstrated states
        optim_pre = optim_actor
        for k in range(cfg.pretrain_updates):  # "bc" pretrains on full batches, "ddpg_bc" on demo batches
            with warnings.catch_warnings():  # a sample size other than the buffer's is intended here
                warnings.filterwarnings("ignore", message="Got conflicting batch_sizes")
                sample = demo_buffer.sample(cfg.batch_size) if cfg.pretrain_actor == "bc" else demo_buffer.sample()
            sample = sample.to(device)
            sample.set("is_demo", torch.ones(sample.shape, dtype=torch.bool, device=sample.device))
            if cfg.pretrain_actor == "bc":
                _bc_update(loss, ac.actor, optim_pre, optim_critic, sample)
                if (k + 1) % cfg.updates_per_cycle == 0:
                    updater.step()
            else:
                _update(loss, optim_pre, optim_critic, sample)
        updater.step()
    if not resumed and cfg.anchor_coef > 0:
        loss.set_reference()  # the pre-trained (or initial) actor is the anchor's reference

    logger = CSVLogger(exp_name="ddpg", log_dir=str(out))
    import gymnasium as gym

    eval_env = gym.make(cfg.env_id, **cfg.make_kwargs)
    bar = tqdm(total=cfg.total_frames, initial=frames, desc=f"DDPG {cfg.env_id}", disable=not progress, unit="step")
    explore = ac.exploration_policy.module[-1]  # the GaussianEpsilonRandomModule
    explore.random_eps = cfg.random_eps_at(frames)  # the schedule's value travels with the weights
    sync_policy_weights(collector, ac.exploration_policy, collect_policy)  # restored / pretrained weights
    asynchronous = cfg.collector == "multiasync"
    if asynchronous:  # seeded once; the workers' env RNGs then run on
        collector.set_seed(cfg.seed * 1_000_003 + cycle)
    it = iter(collector)
    next_ckpt = (frames // cfg.checkpoint_every + 1) * cfg.checkpoint_every if cfg.checkpoint_every else None
    stopped = None
    try:
        while True:
            if frames >= next_eval:
                t0 = time.perf_counter()
                ev = evaluate_policy(ac.actor, cfg.env_id, episodes=cfg.eval_episodes, seed=cfg.eval_seed, env=eval_env)
                timings["evaluate"] += time.perf_counter() - t0
                curve.append([frames + demo_frames, ev["success"]])
                logger.log_scalar("eval/success", ev["success"], step=frames + demo_frames)
                logger.log_scalar("eval/min_grip_object_distance", ev["min_grip_object_distance"], step=frames + demo_frames)
                bar.set_postfix(success=f"{ev['success']:.2f}")
                _atomic_write_text(json.dumps({"curve": curve, "timings": timings, "frames": frames,
                                               "finished": False}, indent=2), out / "curve.json")
                next_eval += cfg.eval_every
                if stop_at_success is not None and ev["success"] >= stop_at_success and frames < cfg.total_frames:
                    stopped = ev["success"]
                    break
            if frames >= cfg.total_frames:
                break
            t0 = time.perf_counter()
            if not asynchronous:  # an async worker is already collecting: re-seeding would wait for it
                collector.set_seed(cfg.seed * 1_000_003 + cycle)
            batch = next(it)
            writer.extend(batch.select(*TRANSITION_KEYS))
            if frames >= cfg.normalizer_frozen_frames:
                ac.update_normalizers(batch)
                ac.goal_normalizer.update(batch["next", "achieved_goal"].reshape(-1, batch["desired_goal"].shape[-1]))
            timings["collect"] += time.perf_counter() - t0
            t0 = time.perf_counter()
            stats = actor_stats = None
            if cfg.n_steps_frames:  # n-step returns early on, one-step from n_steps_frames on
                buffer.n_steps = cfg.n_steps if frames < cfg.n_steps_frames else 1
            for k in range(cfg.updates_per_cycle):
                if cfg.demo_batch_size:  # the demo buffer may sit on another device than the learner
                    demo_rows = sample_with_demos(buffer, demo_buffer, 0, cfg.demo_batch_size).to(device)
                    if buffer.n_steps > 1 and buffer.steps_key not in demo_rows.keys(True):  # demos stay one-step
                        demo_rows.set(buffer.steps_key, torch.ones(*demo_rows.shape, 1, dtype=torch.long, device=device))
                    sample = torch.cat([sample_with_demos(buffer, demo_buffer, cfg.batch_size, 0), demo_rows], 0)
                else:
                    sample = buffer.sample()
                train_actor = frames >= cfg.actor_frozen_frames and k % cfg.policy_delay == 0
                stats = _update(loss, optim_actor, optim_critic, sample, train_actor=train_actor)
                if train_actor:
                    actor_stats = stats
            updater.step()
            explore.random_eps = cfg.random_eps_at(frames + batch.numel())  # for the next batch
            sync_policy_weights(collector, ac.exploration_policy, collect_policy)
            timings["update"] += time.perf_counter() - t0
            frames += batch.numel()
            cycle += 1
            bar.update(batch.numel())
            if cycle % 10 == 0 and stats is not None:
                for key in ("loss_actor", "loss_value", "loss_bc", "bc_weight"):  # the actor's terms: its last update
                    source = actor_stats if actor_stats is not None and key != "loss_value" else stats
                    logger.log_scalar(f"train/{key}", float(source[key].detach()), step=frames)
                logger.log_scalar("train/success_rate_collect", float(batch["next", "is_success"].reshape(batch.shape)[..., -1].mean()), step=frames)
            if next_ckpt is not None and frames >= next_ckpt:
                save()
                next_ckpt += cfg.checkpoint_every
    finally:
        bar.close()
        collector.shutdown()
    save()
    summary = {"curve": curve, "timings": timings, "frames": frames, "finished": stopped is None}
    if stopped is not None:
        summary["stopped_at_success"] = stopped
    _atomic_write_text(json.dumps(summary, indent=2), out / "curve.json")
    _plot_curve(curve, out / "curve.png", title=cfg.env_id)
    return TrainResult(curve=curve, frames=frames, timings=timings, actor=ac.actor, out_dir=out,
                       extra={"device": str(device), "collector": cfg.collector, "num_workers": cfg.num_workers,
                              "stopped_at_success": stopped})


def load_policy(path: str | Path, *, device: str | torch.device = "cpu") -> Any:
    """The trained deterministic actor of a :func:`train_ddpg` run (or of a TBC run), from its checkpoint.

    The actor comes with its observation and goal normalisers, in eval mode, without the exploration noise:
    the policy :func:`train_ddpg` evaluates. The replay buffers and optimisers in the checkpoint are not
    kept.

    Args:
        path: A run folder (holding ``checkpoint.pt``) or a checkpoint file.
        device: Where the actor's parameters go.

    Returns:
        A TensorDict module reading ``observation`` and ``desired_goal`` and writing ``action``; the run's
        :class:`~tbc.training.DDPGConfig` is its ``tbc_config`` attribute and its env steps its
        ``tbc_frames`` attribute.

    Raises:
        FileNotFoundError: No checkpoint at ``path``.
        ValueError: The file is not a readable tbc DDPG checkpoint.

    Example:
        >>> import tempfile
        >>> from tbc.training import DDPGConfig, evaluate_policy, load_policy, train_ddpg
        >>> cfg = DDPGConfig("tbc/FetchPush-v0", total_frames=100, eval_every=100, eval_episodes=2,
        ...                  hidden=(16,), batch_size=8, updates_per_cycle=1, episodes_per_cycle=1)
        >>> run = tempfile.mkdtemp()
        >>> result = train_ddpg(cfg, run, progress=False)
        >>> policy = load_policy(run)
        >>> evaluate_policy(policy, cfg.env_id, episodes=2, seed=cfg.eval_seed)["success"] == result.curve[-1][1]
        True
    """
    from tbc.envs import make_env

    path = Path(path)
    ckpt_path = path / "checkpoint.pt" if path.is_dir() else path
    if not ckpt_path.is_file():
        raise FileNotFoundError(f"no tbc DDPG checkpoint at {ckpt_path}")
    try:
        state = torch.load(ckpt_path, weights_only=False, map_location="cpu", mmap=True)
    except Exception as err:  # noqa: BLE001 - name the file
        raise ValueError(f"{ckpt_path}: unreadable checkpoint ({err})") from err
    _check_checkpoint(state, ckpt_path)
    cfg = DDPGConfig.from_dict(state["config"])
    env = make_env(cfg.env_id, **cfg.make_kwargs)
    ac, _, loss, *_ = _build(replace(cfg, buffer_size=cfg.batch_size), env)  # the buffer is not restored
    loss.load_state_dict(state["loss"])
    env.close()
    actor = ac.actor.to(device).eval()
    actor.tbc_config, actor.tbc_frames = cfg, int(state["frames"])
    return actor


def _update(loss, optim_actor, optim_critic, sample, *, train_actor: bool = True):
    """One gradient step of actor and critic on ``sample``; advances the BC schedule.

    With ``train_actor=False`` only the critic steps (and the BC schedule waits)."""
    if not train_actor:
        loss_value, _ = loss.loss_value(sample)
        optim_critic.zero_grad(set_to_none=True)
        loss_value.backward()
        optim_critic.step()
        weight = torch.as_tensor(float(loss.bc_schedule.value), device=loss_value.device)
        zero = torch.zeros((), device=loss_value.device)
        return {"loss_actor": zero, "loss_value": loss_value.detach(), "loss_bc": zero, "bc_weight": weight}
    stats = loss(sample)
    optim_actor.zero_grad(set_to_none=True)
    optim_critic.zero_grad(set_to_none=True)
    (stats["loss_actor"] + stats["loss_value"] + stats["loss_bc"] + stats["loss_anchor"]).backward()
    optim_actor.step()
    optim_critic.step()
    loss.bc_schedule.step()
    return stats


def _bc_update(loss, actor, optim_actor, optim_critic, sample):
    """One pretraining step: TD for the critic, plain (unfiltered) behaviour cloning for the actor."""
    loss_value, _ = loss.loss_value(sample)
    td = actor(sample.select(*actor.in_keys).clone())
    loss_bc = (td.get("action") - sample.get("action")).pow(2).sum(-1).mean()
    optim_actor.zero_grad(set_to_none=True)
    optim_critic.zero_grad(set_to_none=True)
    (loss_value + loss_bc).backward()
    optim_actor.step()
    optim_critic.step()
