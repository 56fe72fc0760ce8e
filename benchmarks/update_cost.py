"""Where DDPG's wall time goes, and two levers: fused Adam and collection overlapped with updates.

Part ``update``: one DDPG + HER update of the default networks (3 x 256, batch 256) on FetchPush-shaped
data, timed as the trainer runs it (HER sample + :class:`~tbc.objectives.DDPGBCLoss` + both optimiser
steps), with the single-tensor Adam the trainer uses and with ``fused=True``, alternating rounds, median
over rounds.

Part ``floor``: the same update written in plain torch (the same-sized MLPs, normalisation, clipped TD
target, action penalty, fused Adam; no TensorDict, no TorchRL), alternating rounds with the trainer's
update (fused Adam). It bounds what removing the library overhead could gain, and gives the update time
alone per 100 k env steps at the default 40 updates per 100 steps.

Part ``train``: :func:`tbc.training.train_ddpg` on ``tbc/FetchPush-v0`` for ``--frames`` steps, same seed,
for each ``--policy-delays`` value (TD3's delayed actor update; the update part also times the critic-only
update it uses) and each ``--hiddens`` network size (both parts) with ``collector="single"``
(collection and updates take turns on one core) and ``collector="multiasync"``
(one worker process collects the next cycle while the learner updates: two cores); ``--recipes`` adds each
named recipe of :mod:`tbc.recipes.scratch` on its own env (its networks, replay and Adam). Reported: minutes per
100 k env steps (collection + updates, evaluation excluded) and the share of the learner's time spent
waiting for data.

Usage::

    python benchmarks/update_cost.py [--frames 20000] [--parts update floor train] [--name update_cost]
        [--fused-adam] [--collectors single multisync multiasync] [--policy-delays 1 2] [--learner-threads 1]
        [--hiddens 256,256,256 256,256] [--recipes fetch_push] [--batch-sizes 256 128] [--num-envs 1 2]

Writes ``benchmarks/results/<name>.json``. Run it on an otherwise idle machine (``floor`` compares within
alternating rounds, so a loaded machine changes its times but less its ratio).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

_HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(_HERE))  # spawned collector workers re-import this script with the parent's sys.path
from _common import write_result  # noqa: E402

sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
import tbc  # noqa: E402
from tbc.recipes.scratch import SCRATCH_RECIPES, scratch_config  # noqa: E402
from tbc.training.config import DDPGConfig  # noqa: E402

_DEFAULT_HIDDEN = DDPGConfig("tbc/FetchPush-v0").hidden


def _filled(cfg):
    """The trainer's buffer, loss and optimisers for ``cfg``, the buffer holding 20 exploration episodes."""
    import torch

    from tbc.envs import make_env
    from tbc.replay import EpisodeWriter
    from tbc.training.ddpg import TRANSITION_KEYS, _build

    env = make_env(cfg.env_id)
    ac, buffer, loss, _, optim_actor, optim_critic = _build(cfg, env)
    writer = EpisodeWriter(buffer, traj_key=None)
    with torch.no_grad():
        for _ in range(20):
            writer.extend(env.rollout(50, ac.exploration_policy).unsqueeze(0).select(*TRANSITION_KEYS))
    return buffer, loss, optim_actor, optim_critic


def _hidden_suffix(hidden: tuple[int, ...]) -> str:
    """The metric-name suffix of a network size: none for the default, ``/hidden256x256`` otherwise."""
    return "" if hidden == _DEFAULT_HIDDEN else "/hidden" + "x".join(map(str, hidden))


def _suffix(hidden: tuple[int, ...], delay: int) -> str:
    """The metric-name suffix of a (network size, policy delay) setting of part ``train``."""
    return ("" if delay == 1 else f"/policy_delay{delay}") + _hidden_suffix(hidden)


def _setting_suffix(hidden: tuple[int, ...] | None, recipe_name: str | None, delay: int) -> str:
    """The metric-name suffix of a part-``train`` setting: ``/recipe_<name>`` for a recipe, else as above."""
    if recipe_name is not None:
        return ("" if delay == 1 else f"/policy_delay{delay}") + f"/recipe_{recipe_name}"
    return _suffix(hidden, delay)


def _parse_hidden(text: str) -> tuple[int, ...]:
    try:
        sizes = tuple(int(x) for x in text.split(","))
    except ValueError:
        sizes = ()
    if not sizes or min(sizes) < 1:
        raise argparse.ArgumentTypeError(f"--hiddens takes comma-separated positive layer widths like 256,256; got {text!r}")
    return sizes


def _update_part(rounds: int, updates: int, hiddens: tuple[tuple[int, ...], ...] = (_DEFAULT_HIDDEN,)
                 ) -> dict[str, float]:
    out: dict[str, float] = {}
    for hidden in hiddens:
        suffix = _hidden_suffix(hidden)
        out.update({k + suffix: v for k, v in _update_part_one(rounds, updates, hidden).items()})
    return out


def _update_part_one(rounds: int, updates: int, hidden: tuple[int, ...]) -> dict[str, float]:
    import torch

    from tbc.training.config import DDPGConfig
    from tbc.training.ddpg import _update

    cfg = DDPGConfig("tbc/FetchPush-v0", hidden=hidden)
    buffer, loss, optim_actor, optim_critic = _filled(cfg)
    optims = {
        "single_tensor": (optim_actor, optim_critic),
        "fused": (torch.optim.Adam(loss.actor_network_params.values(True, True), lr=cfg.actor_lr, fused=True),
                  torch.optim.Adam(loss.value_network_params.values(True, True), lr=cfg.critic_lr, fused=True)),
    }
    times: dict[str, list[float]] = {k: [] for k in (*optims, "fused_critic_only")}
    sample_times = []
    for _ in range(rounds):
        for name, (oa, oc) in optims.items():
            t0 = time.perf_counter()
            for _ in range(updates):
                _update(loss, oa, oc, buffer.sample())
            times[name].append((time.perf_counter() - t0) / updates * 1e3)
        oa, oc = optims["fused"]  # the update of DDPGConfig(policy_delay > 1) that skips the actor
        t0 = time.perf_counter()
        for _ in range(updates):
            _update(loss, oa, oc, buffer.sample(), train_actor=False)
        times["fused_critic_only"].append((time.perf_counter() - t0) / updates * 1e3)
        t0 = time.perf_counter()
        for _ in range(updates):
            buffer.sample()
        sample_times.append((time.perf_counter() - t0) / updates * 1e3)
    out = {f"update_ms/{k}": round(statistics.median(v), 2) for k, v in times.items()}
    out["sample_ms"] = round(statistics.median(sample_times), 2)
    out["update_speedup_fused"] = round(out["update_ms/single_tensor"] / out["update_ms/fused"], 3)
    return out


def _floor_part(rounds: int, updates: int) -> dict[str, float]:
    import copy

    import torch
    from torch import nn

    from tbc.training.config import DDPGConfig
    from tbc.training.ddpg import _update

    cfg = DDPGConfig("tbc/FetchPush-v0", fused_adam=True)
    buffer, loss, optim_actor, optim_critic = _filled(cfg)
    probe = buffer.sample()
    n_in = probe["observation"].shape[-1] + probe["desired_goal"].shape[-1]
    n_act = probe["action"].shape[-1]

    def mlp(n_out: int, n_extra: int = 0) -> nn.Sequential:
        layers, width = [], n_in + n_extra
        for h in cfg.hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        return nn.Sequential(*layers, nn.Linear(width, n_out))

    actor, critic = nn.Sequential(*mlp(n_act), nn.Tanh()), mlp(1, n_act)
    actor_t, critic_t = copy.deepcopy(actor).requires_grad_(False), copy.deepcopy(critic).requires_grad_(False)
    oa = torch.optim.Adam(actor.parameters(), lr=cfg.actor_lr, fused=True)
    oc = torch.optim.Adam(critic.parameters(), lr=cfg.critic_lr, fused=True)
    mean, std = torch.zeros(n_in), torch.ones(n_in)
    lo = -1.0 / (1.0 - cfg.gamma)

    def plain_update(b) -> None:
        s = ((torch.cat([b["observation"], b["desired_goal"]], -1) - mean) / std).clamp(-5, 5)
        s2 = ((torch.cat([b["next", "observation"], b["next", "desired_goal"]], -1) - mean) / std).clamp(-5, 5)
        with torch.no_grad():
            q2 = critic_t(torch.cat([s2, actor_t(s2)], -1)).squeeze(-1)
            y = (b["next", "reward"].squeeze(-1) + cfg.gamma * q2).clamp(lo, 0.0)
        loss_value = (critic(torch.cat([s, b["action"]], -1)).squeeze(-1) - y).pow(2).mean()
        pi = actor(s)
        critic.requires_grad_(False)
        loss_actor = (-critic(torch.cat([s, pi], -1)).squeeze(-1) + cfg.action_l2 * pi.pow(2).mean(-1)).mean()
        critic.requires_grad_(True)
        oa.zero_grad(set_to_none=True)
        oc.zero_grad(set_to_none=True)
        (loss_value + loss_actor).backward()
        oa.step()
        oc.step()

    times: dict[str, list[float]] = {"tbc": [], "plain_torch": []}
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(updates):
            _update(loss, optim_actor, optim_critic, buffer.sample())
        times["tbc"].append((time.perf_counter() - t0) / updates * 1e3)
        t0 = time.perf_counter()
        for _ in range(updates):
            plain_update(buffer.sample())
        times["plain_torch"].append((time.perf_counter() - t0) / updates * 1e3)
    out = {f"floor/update_ms/{k}": round(statistics.median(v), 2) for k, v in times.items()}
    out["floor/library_overhead_share"] = round(1 - out["floor/update_ms/plain_torch"] / out["floor/update_ms/tbc"], 3)
    per_100k = 0.4 * 1e5 / 1e3 / 60  # updates per 100 k steps at 40 per 100, ms -> minutes
    for k in times:
        out[f"floor/update_minutes_per_100k/{k}"] = round(out[f"floor/update_ms/{k}"] * per_100k, 2)
    return out


def _train_config(frames: int, collector: str, delay: int, hidden: tuple[int, ...] | None, fused_adam: bool,
                  recipe_name: str | None, batch_size: int | None = None, num_envs: int = 1,
                  updates_per_cycle: int | None = None) -> DDPGConfig:
    """The timed run's config: FetchPush with the defaults, or a named recipe (its env, networks and Adam)."""
    common = dict(seed=0, total_frames=frames, eval_every=frames, eval_episodes=10, collector=collector,
                  policy_delay=delay, num_envs=num_envs)
    if collector == "multisync":  # two worker processes collect a cycle's episodes side by side, no policy lag
        common["num_workers"] = 2
    if batch_size is not None:
        common["batch_size"] = batch_size
    if updates_per_cycle is not None:
        common["updates_per_cycle"] = updates_per_cycle
    if recipe_name is not None:
        return scratch_config(recipe_name, **common)
    return DDPGConfig("tbc/FetchPush-v0", fused_adam=fused_adam, hidden=hidden, **common)


def _train_part(frames: int, fused_adam: bool = False, collectors: tuple[str, ...] = ("single", "multiasync"),
                policy_delays: tuple[int, ...] = (1,), rounds: int = 1,
                hiddens: tuple[tuple[int, ...], ...] = (_DEFAULT_HIDDEN,),
                recipes: tuple[str, ...] = (), batch_sizes: tuple[int | None, ...] = (None,),
                num_envs: tuple[int, ...] = (1,),
                updates: tuple[int | None, ...] = (None,)) -> dict[str, float]:
    """Each (hidden or recipe, delay, batch size, envs per collector, updates per cycle, collector) run
    ``rounds`` times, rounds alternating over the settings; a batch size or updates per cycle of ``None`` is
    the config's own (no metric suffix), others add ``/batch<b>`` / ``/updates<u>``; ``num_envs`` other than
    1 add ``/envs<n>``."""
    from tbc.training import train_ddpg

    samples: dict[str, list[float]] = {}
    bases: list[tuple[tuple[int, ...] | None, str | None]] = (
        [(hidden, None) for hidden in hiddens] + [(None, name) for name in recipes])
    settings = [(base, delay, b, n, u) for base in bases for delay in policy_delays for b in batch_sizes
                for n in num_envs for u in updates]

    def suffix_of(hidden, recipe_name, delay, b, n, u) -> str:
        return (_setting_suffix(hidden, recipe_name, delay) + ("" if b is None else f"/batch{b}")
                + ("" if n == 1 else f"/envs{n}") + ("" if u is None else f"/updates{u}"))

    for _ in range(rounds):
        for (hidden, recipe_name), delay, b, n, u in settings:
            suffix = suffix_of(hidden, recipe_name, delay, b, n, u)
            for collector in collectors:
                cfg = _train_config(frames, collector, delay, hidden, fused_adam, recipe_name, b, n, u)
                with tempfile.TemporaryDirectory() as tmp:
                    t0 = time.perf_counter()
                    res = train_ddpg(cfg, tmp, progress=False)
                    wall = time.perf_counter() - t0
                t = res.timings
                work = t["collect"] + t["update"]
                samples.setdefault(f"minutes_per_100k/{collector}{suffix}", []).append(work / res.frames * 1e5 / 60)
                samples.setdefault(f"share_waiting_for_data/{collector}{suffix}", []).append(t["collect"] / work)
                samples.setdefault(f"wall_s/{collector}{suffix}", []).append(wall)
    out = {k: round(statistics.median(v), 3 if k.startswith("share") else 2) for k, v in samples.items()}
    if rounds > 1:  # the spread between rounds beside each median: this machine's noise
        for k, v in samples.items():
            if k.startswith("minutes_per_100k/"):
                out[f"min_{k}"], out[f"max_{k}"] = round(min(v), 2), round(max(v), 2)
    for (hidden, recipe_name), delay, b, n, u in settings:
        suffix = suffix_of(hidden, recipe_name, delay, b, n, u)
        if {"single", "multiasync"} <= set(collectors):
            out[f"speedup_multiasync{suffix}"] = round(out[f"minutes_per_100k/single{suffix}"]
                                                       / out[f"minutes_per_100k/multiasync{suffix}"], 3)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--parts", nargs="+", default=["update", "train"], choices=["update", "floor", "train"])
    parser.add_argument("--frames", type=int, default=20_000)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--updates", type=int, default=100)
    parser.add_argument("--name", default="update_cost", help="results/<name>.json")
    parser.add_argument("--fused-adam", action="store_true", help="part train: DDPGConfig(fused_adam=True) (--recipes keep their own)")
    parser.add_argument("--collectors", nargs="+", default=["single", "multiasync"], choices=["single", "multisync", "multiasync"],
                        help="part train: the collection backends to time (multisync: 2 worker processes)")
    parser.add_argument("--policy-delays", nargs="+", type=int, default=[1],
                        help="part train: DDPGConfig.policy_delay values, each timed with every collector")
    parser.add_argument("--train-rounds", type=int, default=1,
                        help="part train: rounds over the settings (alternating), medians reported, "
                             "and each minutes figure's min_ / max_ over the rounds")
    parser.add_argument("--learner-threads", type=int, default=1,
                        help="torch threads of this (the learner's) process; collector workers keep one")
    parser.add_argument("--hiddens", nargs="+", type=_parse_hidden, default=None,
                        help="parts update and train: actor/critic hidden widths to time, e.g. 256,256,256 256,256")
    parser.add_argument("--recipes", nargs="+", default=[], choices=sorted(SCRATCH_RECIPES),
                        help="part train: time these recipes of tbc.recipes.scratch (their env, networks, "
                             "replay and Adam), after FetchPush with each --hiddens size (none by default "
                             "when --recipes is given)")
    parser.add_argument("--batch-sizes", nargs="+", type=int, default=None,
                        help="part train: DDPGConfig.batch_size values to time (default: each config's own)")
    parser.add_argument("--num-envs", nargs="+", type=int, default=[1],
                        help="part train: DDPGConfig.num_envs values (envs stepped side by side per collector process)")
    parser.add_argument("--updates-per-cycle", nargs="+", type=int, default=None,
                        help="part train: DDPGConfig.updates_per_cycle values to time (default: each config's own)")
    args = parser.parse_args()
    if args.updates_per_cycle is not None and any(u < 1 for u in args.updates_per_cycle):
        parser.error(f"--updates-per-cycle must be >= 1, got {args.updates_per_cycle}")
    if any(n < 1 for n in args.num_envs):
        parser.error(f"--num-envs must be >= 1, got {args.num_envs}")
    if args.batch_sizes is not None and any(b < 1 for b in args.batch_sizes):
        parser.error(f"--batch-sizes must be >= 1, got {args.batch_sizes}")
    if args.hiddens is None:
        args.hiddens = [] if args.recipes else [_DEFAULT_HIDDEN]
    tbc.limit_threads(args.learner_threads)
    metrics: dict[str, float] = {"learner_threads": args.learner_threads}
    if "update" in args.parts:
        metrics.update(_update_part(args.rounds, args.updates, tuple(args.hiddens) or (_DEFAULT_HIDDEN,)))
        print(metrics)
    if "floor" in args.parts:
        metrics.update(_floor_part(args.rounds, args.updates))
        print(metrics)
    if "train" in args.parts:
        metrics.update(_train_part(args.frames, args.fused_adam, tuple(args.collectors), tuple(args.policy_delays),
                                   args.train_rounds, tuple(args.hiddens), tuple(args.recipes),
                                   tuple(args.batch_sizes) if args.batch_sizes else (None,),
                                   tuple(args.num_envs),
                                   tuple(args.updates_per_cycle) if args.updates_per_cycle else (None,)))
    path = write_result(args.name, seeds=[0], metrics=metrics)
    for k, v in metrics.items():
        print(f"{k}: {v}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
