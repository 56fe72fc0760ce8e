"""What one collected env step costs: TorchRL's GymEnv against tbc's BatchedGoalEnv, in TorchRL's Collector.

For each env id, a :class:`torchrl.collectors.Collector` runs the DDPG exploration policy (2 x 256
networks, as the ``fetch_push`` recipe) over whole episodes, as :func:`tbc.training.train_ddpg` does
(``reset_at_each_iter=True``, two episodes per batch, re-seeded before each batch), with

* ``gym``: :func:`tbc.envs.make_env` (TorchRL's ``GymEnv`` + ``StepCounter``), one env;
* ``envs<n>``: :class:`tbc.envs.batched.BatchedGoalEnv` of ``n`` copies (a batch is then ``n`` rows of whole
  episodes: ``2 * n`` episodes for ``n > 2``; 2 for ``n`` = 1 or 2).

and, as the floor, ``raw``: the gymnasium env stepped in a plain loop with the same policy called on each
observation (no TensorDicts, no TorchRL). Reported: the median over alternating rounds of milliseconds per
env step (``ms_per_step/<env>/<setting>``), and each setting's speed-up over ``gym``.

Usage::

    python benchmarks/diagnostics/collection_cost.py [--envs tbc/FetchPush-v0 tbc/YumiConstrainedPush-v0]
        [--num-envs 1 2 4] [--batches 20] [--rounds 3] [--name collection_cost]

Writes ``benchmarks/results/<name>.json``. One thread; run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

_HERE = Path(__file__).resolve().parent.parent  # benchmarks/, for _common
sys.path.insert(0, str(_HERE))
from _common import write_result  # noqa: E402

sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
import tbc  # noqa: E402


def _policy(env_id: str):
    from tbc.envs import make_env
    from tbc.modules import make_ddpg_actor_critic

    env = make_env(env_id)
    spec = env.observation_spec
    return make_ddpg_actor_critic(spec["observation"].shape[-1], spec["desired_goal"].shape[-1],
                                  env.action_spec.shape[-1], hidden=(256, 256))


def _time_collector(env_id: str, num_envs: int | None, policy, batches: int) -> float:
    """ms per env step of a Collector over ``batches`` batches of whole episodes (``None``: make_env)."""
    from torchrl.collectors import Collector
    from torchrl.envs.utils import ExplorationType

    from tbc.collectors import EnvFactory

    rows = 1 if num_envs is None else num_envs
    episodes = max(2, rows)
    factory = EnvFactory(env_id, threads=None, num_envs=rows)
    steps = int(__import__("gymnasium").registry[env_id].max_episode_steps)
    collector = Collector(factory, policy, frames_per_batch=episodes * steps, total_frames=-1, reset_at_each_iter=True,
                          exploration_type=ExplorationType.RANDOM, auto_register_policy_transforms=False)
    try:
        it = iter(collector)
        next(it)  # warm-up: buffers allocated on the first batch
        t0 = time.perf_counter()
        for k in range(batches):
            collector.set_seed(k)
            next(it)
        return (time.perf_counter() - t0) / (batches * episodes * steps) * 1e3
    finally:
        collector.shutdown()


def _time_raw(env_id: str, policy, batches: int) -> float:
    """ms per env step of the gymnasium env in a plain loop, the policy's networks called on each step."""
    import gymnasium as gym
    import torch
    from tensordict import TensorDict
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    env = gym.make(env_id)
    steps = env.spec.max_episode_steps
    n = 0
    t0 = time.perf_counter()
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        for k in range(batches * 2):
            obs, _ = env.reset(seed=k)
            for _ in range(steps):
                td = TensorDict({"observation": torch.from_numpy(obs["observation"]),
                                 "desired_goal": torch.from_numpy(obs["desired_goal"])}, [])
                action = policy(td)["action"].numpy()
                obs, *_ = env.step(action)
                n += 1
    return (time.perf_counter() - t0) / n * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", nargs="+", default=["tbc/FetchPush-v0", "tbc/YumiConstrainedPush-v0"])
    parser.add_argument("--num-envs", nargs="+", type=int, default=[1, 2, 4])
    parser.add_argument("--batches", type=int, default=20, help="timed batches per setting and round")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds over the settings")
    parser.add_argument("--name", default="collection_cost", help="results/<name>.json")
    args = parser.parse_args()
    if any(n < 1 for n in args.num_envs):
        parser.error(f"--num-envs must be >= 1, got {args.num_envs}")
    if args.batches < 1 or args.rounds < 1:
        parser.error("--batches and --rounds must be >= 1")
    tbc.limit_threads(1)
    samples: dict[str, list[float]] = {}
    policies = {env_id: _policy(env_id).exploration_policy for env_id in args.envs}
    for _ in range(args.rounds):
        for env_id in args.envs:
            policy = policies[env_id]
            samples.setdefault(f"ms_per_step/{env_id}/raw", []).append(_time_raw(env_id, policy, args.batches))
            samples.setdefault(f"ms_per_step/{env_id}/gym", []).append(
                _time_collector(env_id, None, policy, args.batches))
            for n in args.num_envs:
                samples.setdefault(f"ms_per_step/{env_id}/envs{n}", []).append(
                    _time_collector(env_id, n, policy, args.batches))
    metrics: dict[str, float] = {k: round(statistics.median(v), 3) for k, v in samples.items()}
    for k, v in samples.items():
        metrics[f"min_{k}"], metrics[f"max_{k}"] = round(min(v), 3), round(max(v), 3)
    for env_id in args.envs:
        gym_ms = metrics[f"ms_per_step/{env_id}/gym"]
        for n in args.num_envs:
            metrics[f"speedup_over_gym/{env_id}/envs{n}"] = round(gym_ms / metrics[f"ms_per_step/{env_id}/envs{n}"], 3)
        metrics[f"minutes_per_100k/{env_id}/gym"] = round(gym_ms * 1e5 / 1e3 / 60, 2)
        for n in args.num_envs:
            metrics[f"minutes_per_100k/{env_id}/envs{n}"] = round(metrics[f"ms_per_step/{env_id}/envs{n}"] * 1e5 / 1e3 / 60, 2)
    path = write_result(args.name, seeds=[], metrics=metrics,
                        extra={"settings": {"batches": args.batches, "rounds": args.rounds, "num_envs": args.num_envs}})
    for k, v in metrics.items():
        if not k.startswith(("min_", "max_")):
            print(f"{k}: {v}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
