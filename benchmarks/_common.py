"""Shared helpers for benchmark scripts: result files in the project's JSON schema."""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import sys
import tempfile
from pathlib import Path
from typing import Any

from tbc._jobs import run_jobs  # noqa: E402,F401 - the benchmarks' process pool is the library's

RESULTS = Path(__file__).resolve().parent / "results"


def _cpu() -> str:
    """The CPU's model name with its family and model numbers (Linux), or ``platform.processor()``."""
    try:
        first = Path("/proc/cpuinfo").read_text().split("\n\n")[0]
    except OSError:
        return platform.processor() or "unknown CPU"
    fields = dict(line.split(":", 1) for line in first.splitlines() if ":" in line)
    fields = {k.strip(): v.strip() for k, v in fields.items()}
    name = fields.get("model name", platform.processor() or "unknown CPU")
    if "cpu family" in fields and "model" in fields:  # "AMD EPYC" alone does not say which generation
        name += f", family {fields['cpu family']} model {fields['model']}"
    return name


def machine() -> str:
    """One line describing this machine (host, architecture, cores, CPU model, Python)."""
    return (f"{platform.node()} {platform.machine()} {os.cpu_count()} cores ({_cpu()}), "
            f"Python {platform.python_version()}")


def write_result(name: str, *, seeds: list[int], metrics: dict[str, float], curves: dict[str, list] | None = None,
                 extra: dict[str, Any] | None = None) -> Path:
    """Atomically write ``benchmarks/results/<name>.json``."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    doc = {
        "command": " ".join([Path(sys.executable).name, *sys.argv]),
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "machine": machine(),
        "seeds": seeds,
        "metrics": metrics,
        "curves": curves or {},
    }
    if extra:
        doc.update(extra)
    path = RESULTS / f"{name}.json"
    fd, tmp = tempfile.mkstemp(dir=RESULTS, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(doc, f, indent=2)
    os.replace(tmp, path)
    return path


def seed_runs(folder: Path):
    """``(seed, run folder, curve.json contents)`` of every ``seed<k>`` run in ``folder`` that has a curve."""
    for run in sorted(Path(folder).glob("seed*")):
        f = run / "curve.json"
        if f.exists():
            yield int(run.name[4:]), run, json.loads(f.read_text())


def steps_to(curve: list[list[float]], level: float) -> float | None:
    """Env steps of the first evaluation at or above ``level`` (``None`` if never reached)."""
    return next((x for x, y in curve if y >= level), None)


def reached(run: Path, level: float) -> bool:
    """Whether the run folder ``run`` (its ``curve.json``) has been evaluated at or above ``level``."""
    f = run / "curve.json"
    return f.exists() and steps_to(json.loads(f.read_text())["curve"], level) is not None


def run_minutes_per_100k(data: dict) -> float:
    """Wall minutes per 100 k env steps of a ``curve.json`` of :func:`tbc.training.train_ddpg`."""
    return round(sum(data["timings"].values()) / data["frames"] * 1e5 / 60, 2)


def step_rate(env, steps: int, rng) -> float:
    """Random-action env steps per second (resets inside the timed loop, as training sees them)."""
    import time

    env.reset(seed=int(rng.integers(1 << 30)))
    actions = rng.uniform(-1, 1, size=(steps, *env.action_space.shape)).astype("float32")
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def speed_benchmark(name: str, reference: str, default_ids: list[str], *, bar: float, doc: str) -> None:
    """CLI of the step-rate benchmarks: tbc envs vs a gymnasium-robotics reference, alternating rounds.

    Writes ``results/<name>.json`` with ``steps_per_s/<id>`` and ``ratio_vs_reference/<id>`` (median over
    rounds of the rate ratio within a round).
    """
    import argparse
    import statistics

    import gymnasium as gym
    import gymnasium_robotics
    import numpy as np

    import tbc

    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--ids", nargs="*", default=default_ids)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    tbc.limit_threads(1)
    gym.register_envs(gymnasium_robotics)
    rng = np.random.default_rng(args.seed)
    ref = gym.make(reference)
    envs = {i: gym.make(i) for i in args.ids}
    rates: dict[str, list[float]] = {i: [] for i in envs}
    ratios: dict[str, list[float]] = {i: [] for i in envs}
    ref_rates = []
    for _ in range(args.rounds):
        for env_id, env in envs.items():
            r_ref = step_rate(ref, args.steps, rng)
            r = step_rate(env, args.steps, rng)
            ref_rates.append(r_ref)
            rates[env_id].append(r)
            ratios[env_id].append(r / r_ref)
    metrics = {f"steps_per_s/{reference}": statistics.median(ref_rates)}
    for env_id in envs:
        metrics[f"steps_per_s/{env_id}"] = statistics.median(rates[env_id])
        metrics[f"ratio_vs_reference/{env_id}"] = statistics.median(ratios[env_id])
    path = write_result(name, seeds=[args.seed], metrics={k: round(v, 3) for k, v in metrics.items()},
                        extra={"reference": reference, "steps_per_round": args.steps, "rounds": args.rounds, "bar": bar})
    for k, v in metrics.items():
        print(f"{k:55s} {v:9.2f}")
    print(f"wrote {path}")


def add_translation_arguments(parser: Any, *, default_recipe: str | None = None) -> None:
    """``--recipe`` / ``--translation KEY=VALUE`` / ``--protocol``: the translation a benchmark runs.

    The translation starts from a recipe's (:mod:`tbc.recipes`; none: the thesis' translation, every option
    off), ``--translation`` changes single :class:`~tbc.recipes.TranslationStage` fields (values as JSON, e.g.
    ``anchor=true gain=0.3 'feedforward_source="teacher"'``) and ``--protocol open-loop`` drops the couplings
    (retry, sync_object). Read it back with :func:`translation_from_args`.
    """
    parser.add_argument("--recipe", default=default_recipe,
                        help="start from this recipe's translation (tbc.recipes; default: the thesis' translation)")
    parser.add_argument("--translation", nargs="*", default=[], metavar="KEY=VALUE",
                        help="change translation options (tbc.recipes.TranslationStage fields, values as JSON)")
    parser.add_argument("--protocol", choices=("recipe", "open-loop"), default="recipe",
                        help="open-loop: the teacher runs its own episode (no retry, no sync_object)")


def translation_from_args(parser: Any, args: Any):
    """The :class:`~tbc.recipes.TranslationStage` of :func:`add_translation_arguments`' flags (usage errors on
    a bad recipe name or option)."""
    from tbc.cli import parse_overrides
    from tbc.recipes import TranslationStage, get_recipe

    try:
        base = get_recipe(args.recipe).translation if args.recipe else TranslationStage()
        t = base.updated(parse_overrides(args.translation))
    except (TypeError, ValueError) as err:
        parser.error(f"--recipe/--translation: {err}")
    return t.open_loop() if args.protocol == "open-loop" else t


def by_push_direction(key: str, rows: list) -> dict[str, float]:
    """Success and final errors of pushes per direction, as metrics under ``<key>/angle<lo>-<hi>/``.

    ``rows``: ``(success, success_any, start-to-goal xy, final object-minus-goal xy)`` per episode. The angle is
    that of the start-to-goal line to the x axis folded into 0-90 degrees; episodes whose goal lies within 5 cm
    of the start are left out. Per bin: ``episodes``, ``success_last``, ``along_median`` (final error along the
    push line, > 0: pushed past) and ``lateral_abs_median``.
    """
    import numpy as np

    out: dict[str, float] = {}
    rows = [r for r in rows if np.linalg.norm(r[2]) > 0.05]
    angle = np.array([np.degrees(np.arctan2(abs(r[2][1]), abs(r[2][0]))) for r in rows])
    for lo, hi in ((0, 30), (30, 60), (60, 90)):
        idx = [i for i, a in enumerate(angle) if lo <= a < hi or (hi == 90 and a == 90)]
        if not idx:
            continue
        unit = [rows[i][2] / np.linalg.norm(rows[i][2]) for i in idx]
        along = [float(rows[i][3] @ n) for i, n in zip(idx, unit, strict=True)]
        lateral = [abs(float(rows[i][3] @ np.array([-n[1], n[0]]))) for i, n in zip(idx, unit, strict=True)]
        sub = f"{key}/angle{lo}-{hi}"
        out[f"{sub}/episodes"] = float(len(idx))
        out[f"{sub}/success_last"] = float(np.mean([rows[i][0] for i in idx]))
        out[f"{sub}/along_median"] = float(np.median(along))
        out[f"{sub}/lateral_abs_median"] = float(np.median(lateral))
    return out
