"""TBC vs DDPG + HER from scratch on the student's target task, same env, seeds and student step budget.

Per target task: translated demos are generated once (teacher scripted policy -> CrossDecode -> tracker in
the student's simulator; successful episodes kept, every student step spent counted), then for each seed a
TBC run (``tbc.pipeline.tbc_config`` defaults + ``--set``) and a scratch run (``DDPGConfig`` defaults,
``total_frames`` = TBC's online frames + the demos' steps) train side by side (``--jobs`` processes).
Runs live in ``runs/tbc/<pair>/<task>/{tbc,scratch}/seed<k>`` and resume from their checkpoints; the
result merges whatever exists (unfinished runs are flagged). ``--variant V`` puts TBC runs in ``tbc_V/``;
``--scratch-variant S`` with ``--scratch-set`` puts scratch runs with other settings in ``scratch_S/``, and a
TBC kind whose name ends in ``_S`` is then compared with ``scratch_S`` instead of ``scratch``.

Usage: python benchmarks/tbc_vs_scratch.py --model runs/zero_shot/<pair>/ae.pt --task Push --seeds 0 --frames 150000
Writes ``benchmarks/results/tbc.json`` (curves ``tbc/<env id>/seed<k>`` and ``scratch/<env id>/seed<k>``,
x = student env steps including the demos'), ``tbc.png`` (success and closest gripper-object approach).
"""

from __future__ import annotations

import argparse
import csv
import json
import signal
import sys
from pathlib import Path

import numpy as np
from _common import (
    RESULTS,
    add_translation_arguments,
    reached,
    run_jobs,
    run_minutes_per_100k,
    seed_runs,
    steps_to,
    translation_from_args,
    write_result,
)

from tbc.cli import parse_overrides, success_level

RUNS = Path(__file__).resolve().parent.parent / "runs" / "tbc"


def _task_root(teacher: str, student: str, task: str) -> Path:
    return RUNS / f"{teacher.lower()}_to_{student.lower()}" / task


def _translator(teacher: str, student: str, task: str, model_path, translation: dict):
    """The translator of the demos: ``translation`` holds ``anchor``, ``hold``,
    ``squeeze_below``, ``teacher_task`` (the teacher's own task, default ``task``) and, where set, the press
    options, ``feedforward``, ``gain``, ``retry``, ``sync_object`` and ``pusher_gap``. ``model_path`` is one
    model file or a list of several (translated as their ensemble, :func:`tbc.models.load_translation_model`)."""
    from tbc.envs import REGISTRY
    from tbc.models import load_translation_model
    from tbc.pipeline import build_translator

    options = dict(translation)
    teacher_task = options.pop("teacher_task", None) or task
    teacher_id, student_id = f"tbc/{teacher}{teacher_task}-v0", f"tbc/{student}{task}-v0"
    paths = [model_path] if isinstance(model_path, (str, Path)) else list(model_path)
    model = load_translation_model(paths, {"robot_a": REGISTRY[teacher_id].robot, "robot_b": REGISTRY[student_id].robot})
    return build_translator(teacher_id, student_id, model, **options)


def check_same_recipe(out: Path, cfg) -> None:
    """Refuse a run whose config differs from its variant's other seeds in more than seed and frame budget.

    A variant is one label in the result file, so its seeds must share one recipe. The BC schedule's length
    (``bc_steps``) follows ``--frames``, so a new seed run with another ``--frames`` would silently train on
    another schedule under the same label. Fields missing from an older run's ``config.json`` count as their
    defaults.
    """
    new = cfg.to_dict()
    for other in sorted(out.parent.glob("seed*/config.json")):
        if other.parent == out:
            continue
        old = type(cfg).from_dict(json.loads(other.read_text())).to_dict()  # as the trainer reads a saved config
        diff = sorted(k for k in set(new) | set(old) if k not in ("seed", "total_frames") and old.get(k) != new.get(k))
        if diff:
            detail = ", ".join(f"{k}={old.get(k)!r} there, {new.get(k)!r} here" for k in diff)
            raise ValueError(f"{out}: {other.parent.name} of the same variant was run with other settings ({detail}); "
                             "give this run another --variant / --scratch-variant, or the same --frames and --set")


def run_one(job: tuple) -> str:
    (kind, seed, teacher, student, task, model_path, frames, scratch_frames, common, overrides, variant, demo_set,
     extend_from, stop_at, scratch_variant, scratch_overrides, translation) = job
    import dataclasses

    import tbc

    tbc.limit_threads(1)
    from tbc.pipeline import DemoSet
    from tbc.pipeline.tbc_training import tbc_config, train_tbc
    from tbc.training import DDPGConfig, train_ddpg

    root = _task_root(teacher, student, task)
    student_id = f"tbc/{student}{task}-v0"
    name = variant if kind == "tbc" else scratch_variant
    out = root / (kind if name is None else f"{kind}_{name}") / f"seed{seed}"
    if stop_at is not None and reached(out, stop_at):
        return str(out)
    if kind == "tbc":
        demos = DemoSet.load(root / f"{demo_set}.pt")
        cfg = tbc_config(student_id, total_frames=extend_from or frames, seed=seed, **common, **overrides)
        cfg = dataclasses.replace(cfg, total_frames=frames)  # an extended run keeps its original BC schedule
        check_same_recipe(out, cfg)
        train_tbc(cfg, demos, out, progress=False, extend=extend_from is not None,
                  stop_at_success=stop_at)
    else:
        if scratch_frames is None:
            scratch_frames = frames + DemoSet.load(root / f"{demo_set}.pt").student_steps  # the same budget
        cfg = DDPGConfig.from_dict({"env_id": student_id, "seed": seed, "total_frames": scratch_frames, **common,
                                    **scratch_overrides})
        check_same_recipe(out, cfg)
        train_ddpg(cfg, out, progress=False, stop_at_success=stop_at, extend=extend_from is not None)
    return str(out)


def _distance_curve(run: Path) -> list[list[float]]:
    f = run / "ddpg" / "scalars" / "eval" / "min_grip_object_distance.csv"
    if not f.exists():
        return []
    with f.open() as fh:
        return [[float(a), float(b)] for a, b in csv.reader(fh)]


def merge(teacher: str, student: str, tasks: list[str]) -> dict:
    curves, dist, metrics, seeds, unfinished, demo_info = {}, {}, {}, set(), [], {}
    previous = RESULTS / "tbc.json"
    if previous.exists():  # keep other tasks' results
        old = json.loads(previous.read_text())
        curves.update(old.get("curves", {}))
        dist.update(old.get("distance_curves", {}))
        metrics.update(old.get("metrics", {}))
        demo_info.update(old.get("demos", {}))
        seeds.update(old.get("seeds", []))
        unfinished = list(old.get("unfinished", []))
    for task in tasks:
        root = _task_root(teacher, student, task)
        env_id = f"tbc/{student}{task}-v0"
        for f in sorted(root.glob("demos*.json")):  # demos.json, and the named sets of --demo-set
            demo_info[env_id if f.stem == "demos" else f"{env_id}:{f.stem}"] = json.loads(f.read_text())
        kind_dirs = {p.name: p for p in sorted(root.glob("*")) if p.is_dir()}
        if "scratch" not in kind_dirs:  # scratch does not depend on the teacher: take the student's own runs
            kind_dirs.update({p.name: p for p in sorted(RUNS.glob(f"*_to_{student.lower()}/{task}/scratch"))[:1]})
        for kind, folder in kind_dirs.items():
            for seed, run, data in seed_runs(folder):
                seeds.add(seed)
                label = f"{kind}/{env_id}/seed{seed}"
                curves[label] = data["curve"]
                dist[label] = _distance_curve(run)
                if label in unfinished:
                    unfinished.remove(label)
                if not data.get("finished"):
                    unfinished.append(label)
                if data["frames"]:
                    metrics[f"minutes_per_100k/{kind}/{env_id}/seed{seed}"] = run_minutes_per_100k(data)
        # every metric from the merged curves (runs on disk and runs kept from earlier results alike), so a
        # label's median covers all its seeds, and a ratio compares the seeds both kinds have
        per_kind = _curves_by_kind(curves, env_id)
        derived = ("steps_to_", "ratio_", "final_success/", "best_success/", "lowest_after_")
        for key in [k for k in metrics if k.startswith(derived) and (f"{env_id}/" in k or k.endswith(env_id))]:
            del metrics[key]  # recomputed below from the merged curves
        for level in (0.5, 0.8, 0.9):
            hits = {kind: {seed: steps_to(c, level) for seed, c in runs.items()} for kind, runs in per_kind.items()}
            med = {}
            for kind, by_seed in hits.items():
                for seed, h in by_seed.items():
                    if h is not None:
                        metrics[f"steps_to_{level}/{kind}/{env_id}/seed{seed}"] = h
                if by_seed and all(h is not None for h in by_seed.values()):
                    med[kind] = float(np.median(list(by_seed.values())))
                    metrics[f"steps_to_{level}/{kind}/{env_id}/median"] = med[kind]
            for kind in med:
                base = _baseline(kind, per_kind)
                if base is None or base not in hits:
                    continue
                common = sorted(set(hits[kind]) & set(hits[base]))
                if common and all(hits[k][seed] is not None for k in (kind, base) for seed in common):
                    name = "" if kind == "tbc" else f"{kind}/"
                    ratio = np.median([hits[kind][k] for k in common]) / np.median([hits[base][k] for k in common])
                    metrics[f"ratio_steps_to_{level}/{name}{env_id}"] = round(float(ratio), 3)
                    metrics[f"ratio_seeds/{name}{env_id}"] = len(common)
        for kind, runs in per_kind.items():
            if runs:
                metrics[f"final_success/{kind}/{env_id}/median"] = float(np.median([c[-1][1] for c in runs.values()]))
                metrics[f"best_success/{kind}/{env_id}/median"] = float(
                    np.median([max(y for _, y in c) for c in runs.values()]))
                lows = {seed: _lowest_after(c, 0.9) for seed, c in runs.items()}
                for seed, low in lows.items():
                    if low is not None:
                        metrics[f"lowest_after_0.9/{kind}/{env_id}/seed{seed}"] = low
                if all(low is not None for low in lows.values()):
                    metrics[f"lowest_after_0.9/{kind}/{env_id}/median"] = float(np.median(list(lows.values())))
    write_result("tbc", seeds=sorted(seeds), metrics=metrics, curves=curves,
                 extra={"distance_curves": dist, "demos": demo_info, "unfinished": unfinished})
    _plot(curves, dist, RESULTS / "tbc.png")
    return metrics


def _curves_by_kind(curves: dict, env_id: str) -> dict[str, dict[int, list]]:
    """``{kind: {seed: curve}}`` of the labels ``<kind>/<env_id>/seed<k>`` in ``curves``."""
    out: dict[str, dict[int, list]] = {}
    tail = f"/{env_id}/seed"
    for label, curve in curves.items():
        head, sep, seed = label.rpartition(tail)
        if sep and head and "/" not in head and seed.isdigit():
            out.setdefault(head, {})[int(seed)] = curve
    return {kind: dict(sorted(runs.items())) for kind, runs in sorted(out.items())}


def _lowest_after(curve: list, level: float) -> float | None:
    """The lowest success of the evaluations after the first one at or above ``level`` (does it hold?);
    ``None`` without such an evaluation or any after it."""
    first = next((i for i, (_, y) in enumerate(curve) if y >= level), None)
    if first is None or first + 1 >= len(curve):
        return None
    return min(y for _, y in curve[first + 1:])


def _baseline(kind: str, kinds) -> str | None:
    """The scratch kind a TBC kind is compared with: ``scratch_S`` when ``kind`` ends in ``_S``, else ``scratch``."""
    if kind.startswith("scratch"):
        return None
    for other in kinds:
        if other.startswith("scratch_") and kind.endswith("_" + other.removeprefix("scratch_")):
            return other
    return "scratch"


def _plot(curves: dict, dist: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    envs = sorted({label.split("/", 1)[1].rsplit("/", 1)[0] for label in curves})
    fig, axes = plt.subplots(2, max(1, len(envs)), figsize=(5.6 * max(1, len(envs)), 6.6), squeeze=False)
    palette = [c for c in plt.get_cmap("tab10").colors if c != plt.get_cmap("tab10").colors[1]]  # orange: scratch
    kinds = sorted({label.split("/", 1)[0] for label in curves})
    styles = {}
    for i, kind in enumerate(k for k in kinds if not k.startswith("scratch")):
        styles[kind] = {"color": palette[i % len(palette)], "linestyle": "-"}
    for i, kind in enumerate(k for k in kinds if k.startswith("scratch")):
        styles[kind] = {"color": "tab:orange", "linestyle": ["-", "--", ":"][i % 3]}
    for col, env_id in enumerate(envs):
        shown = set()
        for label, curve in sorted(curves.items()):
            kind, rest = label.split("/", 1)
            if not rest.startswith(env_id + "/") or not curve:
                continue
            x, y = zip(*curve, strict=True)
            # one legend entry per kind (its seeds share the style)
            axes[0, col].plot(x, y, alpha=0.75, lw=1.2, label=None if kind in shown else kind, **styles[kind])
            shown.add(kind)
            if dist.get(label):
                dx, dy = zip(*dist[label], strict=True)
                axes[1, col].plot(dx, dy, alpha=0.75, lw=1.2, **styles[kind])
        axes[0, col].set_title(env_id)
        axes[0, col].set_ylabel("success (100 fixed episodes)")
        axes[0, col].set_ylim(-0.02, 1.02)
        axes[0, col].legend(fontsize=7, title="kind (one line per seed)", title_fontsize=7)
        axes[1, col].set_ylabel("closest gripper-object distance [m]")
        axes[1, col].set_xlabel("student env steps (TBC: demo steps included)")
        for ax in axes[:, col]:
            ax.grid(alpha=0.3)
            ax.xaxis.set_major_formatter(lambda v, _pos: f"{v / 1000:g} k")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def make_demos(teacher: str, student: str, task: str, model_path: str | list[str], attempts: int, seed: int, keep: str,
               name: str = "demos", translation: dict | None = None) -> None:
    import tbc

    tbc.limit_threads(1)
    from tbc.pipeline.tbc_training import collect_translated_demos

    root = _task_root(teacher, student, task)
    root.mkdir(parents=True, exist_ok=True)
    if (root / f"{name}.pt").exists():
        return
    translation = {"anchor": False, "hold": False, "squeeze_below": None, "teacher_task": None, **(translation or {})}
    tr = _translator(teacher, student, task, model_path, translation)
    demos = collect_translated_demos(tr, attempts, seed=seed, keep=keep)
    demos.save(root / f"{name}.pt")
    td = demos.transitions
    ends = td["next", "done"].squeeze(-1).nonzero().squeeze(-1)
    reward_last = td["next", "reward"].squeeze(-1)[ends]
    n_success = int((reward_last == 0).sum())
    (root / f"{name}.json").write_text(json.dumps({
        "model": str(model_path) if isinstance(model_path, (str, Path)) else [str(p) for p in model_path], **translation, "teacher_task": translation["teacher_task"] or task, "keep": keep, "attempts": demos.attempts, "episodes": demos.episodes,
        "successful_episodes": n_success, "student_steps": demos.student_steps, "seed": seed,
        "zero_shot_success": n_success / demos.attempts if keep != "success" else demos.success_rate}, indent=2))
    print(f"{task}: kept {demos.episodes} of {demos.attempts} translated episodes ({n_success} successful, "
          f"{demos.student_steps} student steps)", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teacher", default="Fetch")
    parser.add_argument("--student", default="YumiConstrained")
    parser.add_argument("--tasks", nargs="+", default=["Push"])
    parser.add_argument("--model", type=Path, nargs="+", required=False,
                        help="shared-space model file(s); several are translated as their ensemble")
    parser.add_argument("--demo-attempts", type=int, default=200, help="translated episodes run for demos")
    parser.add_argument("--keep", default="moved", choices=["success", "moved", "all"],
                        help="which translated episodes become demos (see collect_translated_demos)")
    parser.add_argument("--demo-seed", type=int, default=3_000_000)
    add_translation_arguments(parser)  # the demos' translation
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--frames", type=int, default=150_000, help="TBC online frames (scratch gets + demo steps)")
    parser.add_argument("--scratch-frames", type=int, default=None,
                        help="scratch budget (default: TBC's online frames + the demos' student steps)")
    parser.add_argument("--eval-every", type=int, default=10_000)
    parser.add_argument("--eval-episodes", type=int, default=100)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--kinds", nargs="+", default=["tbc", "scratch"], choices=["tbc", "scratch"])
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="TBC config overrides (JSON values)")
    parser.add_argument("--variant", default=None, help="ablation name: TBC runs go to tbc_<variant>/")
    parser.add_argument("--scratch-set", nargs="*", default=[], metavar="KEY=VALUE",
                        help="scratch config overrides (JSON values); needs --scratch-variant")
    parser.add_argument("--scratch-variant", default=None,
                        help="scratch runs go to scratch_<name>/ and are the baseline of TBC kinds ending in _<name>")
    parser.add_argument("--demo-set", default="demos",
                        help="name of the demo set (runs/tbc/<pair>/<task>/<name>.pt): one per model / keep rule")
    parser.add_argument("--extend-from", type=int, default=None, metavar="FRAMES",
                        help="train finished TBC runs of FRAMES online frames further, to --frames (their BC "
                             "schedule, set by FRAMES, unchanged), and finished scratch runs to --scratch-frames")
    parser.add_argument("--stop-at", type=success_level, default=None, metavar="SUCCESS",
                        help="stop each run after its first evaluation at or above SUCCESS (resumable; flagged "
                             "unfinished); runs that already reached it are skipped")
    parser.add_argument("--merge-only", action="store_true")
    parser.add_argument("--demos-only", action="store_true",
                        help="make the demo set (if missing) and stop: for bc_pretraining.py or a later run")
    args = parser.parse_args()
    if bool(args.scratch_set) != (args.scratch_variant is not None):
        parser.error("--scratch-set and --scratch-variant go together (other scratch settings need their own folder)")
    if not args.merge_only:
        if "tbc" in args.kinds and (not args.model or not all(p.exists() for p in args.model)):
            parser.error(f"--model must name existing shared-space model files, got {args.model}")
        model = str(args.model[0]) if args.model and len(args.model) == 1 else [str(p) for p in args.model or []]
        try:
            overrides = parse_overrides(args.set)
            scratch_overrides = parse_overrides(args.scratch_set)
        except ValueError as err:
            parser.error(str(err))
        common = {"eval_every": args.eval_every, "eval_episodes": args.eval_episodes,
                  "checkpoint_every": args.eval_every}
        translation = translation_from_args(parser, args).to_dict()
        for task in args.tasks if "tbc" in args.kinds else []:
            if not args.demo_set.startswith("demos"):
                parser.error(f"--demo-set must start with 'demos', got {args.demo_set!r}")
            make_demos(args.teacher, args.student, task, model, args.demo_attempts, args.demo_seed, args.keep,
                       args.demo_set, translation)
        if args.demos_only:
            return
        jobs = [(kind, seed, args.teacher, args.student, task, model, args.frames, args.scratch_frames, common,
                 overrides, args.variant, args.demo_set, args.extend_from, args.stop_at, args.scratch_variant,
                 scratch_overrides, translation) for task in args.tasks for seed in args.seeds for kind in args.kinds]
        # SIGTERM must reach the workers too: SystemExit leaves the loop, which terminates them
        signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
        for out in run_jobs(run_one, jobs, args.jobs, one_job_per_process=True):
            print("finished", out, flush=True)
            merge(args.teacher, args.student, args.tasks)
    metrics = merge(args.teacher, args.student, args.tasks)
    print(json.dumps(metrics, indent=2))


if __name__ == "__main__":
    main()
