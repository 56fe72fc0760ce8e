"""Collect recipe runs of ``examples/transfer.py`` into ``benchmarks/results/recipes.json``.

Each run folder holds ``recipe.json`` (the recipe and scale it ran), ``summary.json`` and ``timings.json``. The
runs are made with the one command, from an empty folder::

    python examples/transfer.py --recipe fetch_to_yumiconstrained/push --out runs/recipes/push --jobs 2 --workers 2

then collected::

    python benchmarks/recipes.py runs/recipes/push [more run folders ...]

Metrics per recipe ``<r>``: ``<r>/zero_shot_success_last`` and ``_any`` (the recipe's own protocol),
``<r>/zero_shot/<protocol>/success_last`` and ``_any`` (every protocol evaluated), ``<r>/zero_shot_episodes``,
``<r>/demos_kept``, ``<r>/demo_steps``, ``<r>/steps_to_<level>/{tbc,scratch}/median`` and ``<r>/ratio_steps_to_0.9``
(where the training stage ran), ``<r>/minutes`` and ``<r>/scale``. Curves ``<r>/{tbc,scratch}/seed<k>``. A run
folder collected again replaces its recipe's entries; the other recipes' stay.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from _common import RESULTS, write_result


def collect(run: Path, *, wall_clock: bool = False) -> tuple[str, dict[str, float], dict[str, list], list[int]]:
    """Metrics and curves of one run folder (``wall_clock``: minutes from its first file to its summary)."""
    try:
        recipe = json.loads((run / "recipe.json").read_text())
        summary = json.loads((run / "summary.json").read_text())
    except FileNotFoundError as err:
        raise SystemExit(f"{run}: not a finished transfer.py run folder ({err.filename} missing)") from None
    name = summary["recipe"]
    own = "coupled" if recipe["recipe"]["translation"]["retry"] or recipe["recipe"]["translation"]["sync_object"] \
        else "open-loop"
    m: dict[str, float] = {f"{name}/scale": summary["scale"]}
    for protocol, zs in summary.get("zero_shot", {}).items():
        m[f"{name}/zero_shot/{protocol}/success_last"] = zs["success"]
        m[f"{name}/zero_shot/{protocol}/success_any"] = zs["success_any"]
        m[f"{name}/zero_shot_episodes"] = zs["episodes"]
    if own in summary.get("zero_shot", {}):
        m[f"{name}/zero_shot_success_last"] = summary["zero_shot"][own]["success"]
        m[f"{name}/zero_shot_success_any"] = summary["zero_shot"][own]["success_any"]
    if "demos" in summary:
        m[f"{name}/demos_kept"] = summary["demos"]["episodes"]
        m[f"{name}/demo_attempts"] = summary["demos"]["attempts"]
        m[f"{name}/demo_steps"] = summary["demos"]["student_steps"]
    curves: dict[str, list] = {}
    training = summary.get("training")
    if training:
        for key, value in training["steps"].items():
            if key.endswith("/median") or key == "ratio_steps_to_0.9":
                kind_level = key.split("/")
                new = key if key == "ratio_steps_to_0.9" else f"{kind_level[1]}/{kind_level[0]}/median"
                if value is not None:
                    m[f"{name}/{new}"] = value
        curves = {f"{name}/{k}": v for k, v in training["curves"].items()}
    timings = run / "timings.json"
    if timings.exists() and not wall_clock:
        m[f"{name}/minutes"] = round(sum(json.loads(timings.read_text()).values()) / 60, 1)
    else:  # wall clock from its oldest file to its summary (a run begun before timings.json was kept)
        first = min(f.stat().st_mtime for f in run.rglob("*") if f.is_file())
        m[f"{name}/minutes"] = round(((run / "summary.json").stat().st_mtime - first) / 60, 1)
    return name, m, curves, summary.get("seeds", [])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+", help="run folders of examples/transfer.py")
    parser.add_argument("--wall-clock", action="store_true",
                        help="minutes of wall clock from each folder's oldest file to its summary.json (for runs begun "
                             "before timings.json was kept) instead of timings.json")
    parser.add_argument("--seeds-note", default=None,
                        help="how the seeds relate to tuning (shown on the results page; default: the file's, or "
                             "a note that the training seeds are as listed)")
    args = parser.parse_args()
    previous = RESULTS / "recipes.json"
    metrics, curves, seeds, runs = {}, {}, set(), {}
    note = "training seeds as listed; zero-shot on the recipe's held-out seeds (9 000 000+)"
    if previous.exists():
        old = json.loads(previous.read_text())
        metrics, curves, seeds = old["metrics"], old["curves"], set(old["seeds"])
        runs, note = old.get("runs", {}), old.get("seeds_note", note)
    for run in args.runs:
        name, m, c, s = collect(run, wall_clock=args.wall_clock)
        metrics = {k: v for k, v in metrics.items() if not k.startswith(f"{name}/")}
        curves = {k: v for k, v in curves.items() if not k.startswith(f"{name}/")}
        metrics.update(m)
        curves.update(c)
        seeds.update(s)
        summary = json.loads((run / "summary.json").read_text())
        stages = [k for k in ("twins", "shared_space", "zero_shot", "demos", "training") if k in summary]
        runs[name] = {"seeds": s if "training" in summary else [], "scale": summary["scale"], "until": stages[-1]}
        print(name, {k.split("/", 2)[2]: v for k, v in m.items()})
    print(write_result("recipes", seeds=sorted(seeds), metrics=metrics, curves=curves,
                       extra={"seeds_note": args.seeds_note or note, "runs": runs}))


if __name__ == "__main__":
    main()
