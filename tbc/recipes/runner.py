"""Run a recipe end to end in one folder: twins -> shared space -> zero-shot -> demos -> TBC vs scratch.

Every stage writes its outputs into the run folder and is skipped (or continued) when they exist, so a
killed run started again with the same command resumes and ends with the same result. The folder records
its recipe (``recipe.json``); a folder made by another recipe or scale is refused.

Layout of ``out``::

    recipe.json                      the recipe's every setting, and the scale
    twins/                           the twin dataset (chunked, resumable)
    shared_space/restart<r>.pt       one model per restart, restart<r>.val.json its validation score
    shared_space/selection.json      the restarts ranked by validation, the chosen ones
    zero_shot/<protocol>.json        held-out zero-shot success per protocol (resumable)
    demos/ and demos.pt              translated demonstrations (resumable by chunk)
    translated_episode.png           teacher beside student, one held-out translated episode
    tbc/seed<k>/, scratch/seed<k>/   the trainings (resume from their checkpoints)
    summary.json, comparison.png     the figures of the run
    timings.json                     wall seconds per stage, added up over resumed invocations

Example:
    >>> import tempfile
    >>> from tbc.recipes import get_recipe, run_recipe
    >>> r = get_recipe("fetch_to_yumiconstrained/pickandplace").at_scale(0.004)
    >>> s = run_recipe(r, tempfile.mkdtemp(), until="zero_shot", progress=False)  # doctest: +SKIP
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from tbc._io import atomic_write_text
from tbc.recipes.recipe import Recipe

__all__ = ["STAGES", "run_recipe", "summary_table"]

STAGES = ("twins", "shared_space", "zero_shot", "demos", "training")
LEVELS = (0.5, 0.8, 0.9)


def _check_folder(out: Path, recipe: Recipe, scale: float) -> None:
    doc = {"recipe": recipe.describe(), "scale": scale}
    path = out / "recipe.json"
    if path.exists():
        saved = json.loads(path.read_text())
        if saved != json.loads(json.dumps(doc)):
            raise ValueError(f"{out} holds a run of another recipe or scale ({saved.get('recipe', {}).get('name')} "
                             f"at scale {saved.get('scale')}); use another --out")
        return
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(json.dumps(doc, indent=2), path)


def _models(recipe: Recipe, paths: list[Path]):
    from tbc.models import load_translation_model

    return load_translation_model(paths, {"robot_a": recipe.teacher, "robot_b": recipe.student})


def _shared_space(recipe: Recipe, twins: Any, out: Path, progress: bool) -> dict[str, Any]:
    """Train the restarts, score each on the validation seeds, choose the best (or the best ``ensemble``)."""
    from tbc.pipeline import fit_shared_space
    from tbc.pipeline.resumable import evaluate_translation

    stage = recipe.shared_space
    folder = out / "shared_space"
    folder.mkdir(parents=True, exist_ok=True)
    sel_path = folder / "selection.json"
    if sel_path.exists():
        return json.loads(sel_path.read_text())
    scores = []
    for r in range(stage.restarts):
        path = folder / f"restart{r}.pt"
        if not path.exists():
            fit_shared_space(twins, stage.config(r), out_path=path, progress=progress)
        if stage.validation_episodes:
            seeds = range(stage.validation_seed, stage.validation_seed + stage.validation_episodes)
            tr = recipe.translation.build(recipe.teacher, recipe.student, recipe.task, _models(recipe, [path]))
            res = evaluate_translation(tr, seeds, folder / f"restart{r}.val.json",
                                       identity={"translation": recipe.translation.to_dict()}, progress=progress)
            scores.append(res["success"])
        else:
            scores.append(None)
    order = sorted(range(stage.restarts), key=lambda r: (-(scores[r] or 0.0), r))  # ties: the earlier restart
    chosen = sorted(order[:stage.ensemble])
    sel = {"validation_success": scores, "ranked": order, "chosen": chosen,
           "models": [f"restart{r}.pt" for r in chosen]}
    atomic_write_text(json.dumps(sel, indent=2), sel_path)
    return sel


def _side_by_side(translator: Any, seed: int, path: Path, frames: int = 6) -> None:
    """Render one translated episode: the teacher's frames above the student's, ``frames`` moments."""
    import numpy as np
    from PIL import Image

    shots: list[tuple[np.ndarray, np.ndarray]] = []
    envs = (translator.teacher_env.unwrapped, translator.student_env.unwrapped)
    for env in envs:
        env.render_mode = "rgb_array"
    try:
        translator.run(seed, observer=lambda: shots.append((envs[0].render(), envs[1].render())))
    finally:
        for env in envs:
            env.close()
            env.render_mode = None
    picks = np.linspace(0, len(shots) - 1, frames).round().astype(int)
    top = np.concatenate([shots[i][0] for i in picks], axis=1)
    bottom = np.concatenate([shots[i][1] for i in picks], axis=1)
    tmp = path.with_name(path.name + ".tmp")
    Image.fromarray(np.concatenate([top, bottom], axis=0)).save(tmp, format="PNG")
    os.replace(tmp, path)


def _train_one(job: tuple) -> str:
    """One training run (TBC or scratch) of a recipe, in its own process."""
    kind, recipe, seed, out, demo_steps = job
    import tbc

    tbc.limit_threads(1)
    from tbc.pipeline import DemoSet, train_tbc
    from tbc.training import train_ddpg

    run = Path(out) / kind / f"seed{seed}"
    stop = recipe.training.stop_at
    if stop is not None and (run / "curve.json").exists() and any(
            y >= stop for _, y in json.loads((run / "curve.json").read_text())["curve"]):
        return str(run)  # stopped at its level: resuming it would train (and evaluate) once more
    if kind == "tbc":
        train_tbc(recipe.training.tbc_config(recipe.target_id, seed=seed), DemoSet.load(Path(out) / "demos.pt"),
                  run, progress=False, stop_at_success=recipe.training.stop_at)
    else:
        # extend: a run made with a shorter budget continues from its checkpoint (the same as a longer run)
        train_ddpg(recipe.training.scratch_config(recipe.target_id, seed=seed, demo_steps=demo_steps), run,
                   progress=False, stop_at_success=recipe.training.stop_at, extend=True)
    return str(run)


def _run_jobs(fn: Callable[[tuple], str], jobs: list[tuple], processes: int, progress: bool) -> None:
    """``fn`` over ``jobs`` in ``processes`` spawned workers (in this process when 1), with a progress bar."""
    from tqdm import tqdm

    bar = tqdm(total=len(jobs), desc="trainings", disable=not progress)
    if processes <= 1:
        for job in jobs:
            fn(job)
            bar.update(1)
        bar.close()
        return
    from tbc._jobs import run_jobs

    try:
        for _ in run_jobs(fn, jobs, processes):
            bar.update(1)
    finally:
        bar.close()


class _StageClock:
    """Wall seconds per stage, added up over the invocations of a run (``timings.json``; a resumed stage adds
    the time of its remaining work)."""

    def __init__(self, out: Path) -> None:
        import time

        self.path, self._time = out / "timings.json", time.perf_counter
        self.seconds: dict[str, float] = json.loads(self.path.read_text()) if self.path.exists() else {}
        self.t0 = self._time()

    def done(self, stage: str) -> None:
        now = self._time()
        self.seconds[stage] = round(self.seconds.get(stage, 0.0) + now - self.t0, 1)
        self.t0 = now
        atomic_write_text(json.dumps(self.seconds, indent=2), self.path)


def _steps_to(curve: list[list[float]], level: float) -> float | None:
    return next((x for x, y in curve if y >= level), None)


def _median(values: list[float | None]) -> float | None:
    import statistics

    if not values or any(v is None for v in values):
        return None  # a seed that never reached the level: no median of steps
    return float(statistics.median(values))


def _training_summary(recipe: Recipe, out: Path, seeds: tuple[int, ...]) -> dict[str, Any]:
    curves: dict[str, list] = {}
    for kind in ("tbc", "scratch"):
        for seed in seeds:
            f = out / kind / f"seed{seed}" / "curve.json"
            if f.exists():
                curves[f"{kind}/seed{seed}"] = json.loads(f.read_text())["curve"]
    steps: dict[str, Any] = {}
    for kind in ("tbc", "scratch"):
        for level in LEVELS:
            per_seed = [_steps_to(curves.get(f"{kind}/seed{s}", []), level) for s in seeds]
            steps[f"{kind}/steps_to_{level}"] = per_seed
            steps[f"{kind}/steps_to_{level}/median"] = _median(per_seed)
    t, s = steps["tbc/steps_to_0.9/median"], steps["scratch/steps_to_0.9/median"]
    steps["ratio_steps_to_0.9"] = None if t is None or s is None else t / s
    return {"curves": curves, "steps": steps}


def _plot(curves: dict[str, list], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6))
    for label, curve in sorted(curves.items()):
        if curve:
            x, y = zip(*curve, strict=True)
            ax.plot(x, y, color="tab:blue" if label.startswith("tbc") else "tab:gray", alpha=0.8, label=label)
    ax.set_xlabel("student env steps (TBC: demos included)")
    ax.set_ylabel("success")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    tmp = path.with_name(path.name + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


def summary_table(summary: dict[str, Any]) -> str:
    """The run's figures as a plain-text table (what the command prints at the end)."""
    lines = [f"recipe {summary['recipe']} (scale {summary['scale']})"]
    for protocol, zs in summary.get("zero_shot", {}).items():
        lines.append(f"  zero-shot, {protocol:9s}: success {zs['success']:.3f} at the last step, "
                     f"{zs['success_any']:.3f} at any step ({zs['episodes']} held-out episodes)")
    if "demos" in summary:
        d = summary["demos"]
        lines.append(f"  demos: {d['episodes']} of {d['attempts']} translated episodes kept, "
                     f"{d['student_steps']} student steps charged to TBC")
    steps = summary.get("training", {}).get("steps")
    if steps:
        def fmt(v: float | None) -> str:
            return "-" if v is None else f"{v / 1000:.0f} k"

        lines.append("  steps to success (median over seeds): " + ", ".join(
            f"{lvl}: TBC {fmt(steps[f'tbc/steps_to_{lvl}/median'])} / scratch "
            f"{fmt(steps[f'scratch/steps_to_{lvl}/median'])}" for lvl in LEVELS))
        ratio = steps["ratio_steps_to_0.9"]
        lines.append(f"  ratio TBC / scratch to 0.9: {'-' if ratio is None else f'{ratio:.3f}'}")
    return "\n".join(lines)


def run_recipe(recipe: Recipe, out: str | os.PathLike, *, scale: float = 1.0, seeds: tuple[int, ...] | None = None,
               jobs: int = 1, workers: int = 1, until: str = "training", picture: bool = True,
               progress: bool = True) -> dict[str, Any]:
    """Run ``recipe`` (at ``scale``) in the folder ``out``, resuming whatever is already there.

    Args:
        recipe: The recipe (:func:`tbc.recipes.get_recipe`).
        out: Run folder.
        scale: Multiplies the recipe's counts (:meth:`Recipe.at_scale`); 1 runs the recipe as measured.
        seeds: Training seeds (default: the recipe's).
        jobs: Training processes at a time (TBC and scratch runs of every seed).
        workers: Twin-generation worker processes (the data does not depend on it).
        until: Last stage to run, one of :data:`STAGES`.
        picture: Render one held-out translated episode (teacher above student) to ``translated_episode.png``.
        progress: Show a progress bar per stage.

    Returns:
        The summary (also written to ``out/summary.json``).

    Raises:
        ValueError: On a bad ``until``, ``jobs`` or ``scale``, or a folder that holds another recipe's run.
    """
    if until not in STAGES:
        raise ValueError(f"until must be one of {STAGES}, got {until!r}")
    for name, v in (("jobs", jobs), ("workers", workers)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name} must be a positive int, got {v!r}")
    scaled = recipe.at_scale(scale)
    seeds = tuple(scaled.training.seeds if seeds is None else seeds)
    out = Path(out)
    _check_folder(out, scaled, scale)
    from tbc.data import generate_twins
    from tbc.pipeline.resumable import collect_demos_resumable, evaluate_translation

    stop = STAGES.index(until)
    clock = _StageClock(out)
    summary: dict[str, Any] = {"recipe": recipe.name, "scale": scale, "seeds": list(seeds)}
    twins = generate_twins(scaled.twins.config(recipe.teacher, recipe.student, workers=workers), out / "twins",
                           progress=progress)
    summary["twins"] = {"episodes": len(twins), "rejection_rate": twins.meta["rejection_rate"]}
    clock.done("twins")
    if stop >= 1:
        sel = _shared_space(scaled, twins, out, progress)
        summary["shared_space"] = sel
        model = _models(scaled, [out / "shared_space" / m for m in sel["models"]])
        clock.done("shared_space")
    if stop >= 2:
        summary["zero_shot"] = {}
        for protocol, translation in scaled.protocols().items():
            tr = translation.build(recipe.teacher, recipe.student, recipe.task, model)
            res = evaluate_translation(tr, scaled.zero_shot.seeds(), out / "zero_shot" / f"{protocol}.json",
                                       identity={"translation": translation.to_dict(), "models": sel["models"]},
                                       progress=progress)
            summary["zero_shot"][protocol] = {k: v for k, v in res.items() if k != "rows"}
            if picture and protocol == scaled.translation.protocol and not (out / "translated_episode.png").exists():
                try:
                    _side_by_side(tr, scaled.zero_shot.seed, out / "translated_episode.png")
                except Exception as err:  # no GL context: the figures stand, the picture is said to be missing
                    import warnings

                    warnings.warn(f"translated_episode.png not rendered ({type(err).__name__}: {err}); set "
                                  "MUJOCO_GL=osmesa (Debian's libosmesa6) or egl before importing tbc", stacklevel=2)
        clock.done("zero_shot")
    if stop >= 3:
        demo_path = out / "demos.pt"
        from tbc.pipeline import DemoSet

        if demo_path.exists():
            demos = DemoSet.load(demo_path)
        else:
            tr = scaled.demo_translation.build(recipe.teacher, recipe.student, recipe.task, model)
            demos = collect_demos_resumable(tr, scaled.demos.attempts, out / "demos", seed=scaled.demos.seed,
                                            identity={"translation": scaled.demo_translation.to_dict(),
                                                      "models": sel["models"]},
                                            progress=progress)
            demos.save(demo_path)
        summary["demos"] = {"episodes": demos.episodes, "attempts": demos.attempts,
                            "student_steps": demos.student_steps}
        clock.done("demos")
    if stop >= 4:
        jobs_list = [(kind, scaled, seed, str(out), demos.student_steps) for seed in seeds for kind in ("tbc", "scratch")]
        _run_jobs(_train_one, jobs_list, jobs, progress)
        summary["training"] = _training_summary(scaled, out, seeds)
        _plot(summary["training"]["curves"], out / "comparison.png", f"{recipe.name}: TBC vs scratch")
        clock.done("training")
    atomic_write_text(json.dumps(summary, indent=2), out / "summary.json")
    return summary
