"""Write the results page, ``BENCHMARKS.md``, from the result files and the recipes (nothing typed by hand).

Usage::

    python benchmarks/report.py            # rewrite BENCHMARKS.md
    python benchmarks/report.py --check    # exit 1 if BENCHMARKS.md is not what the result files say

Sections: the transfer recipes (zero-shot by protocol, TBC vs scratch, as recorded and as reproduced by the one
command in ``results/recipes.json``), ``make demo`` (``results/quick_pipeline.json``), the RL engine from scratch
(the scratch recipes' curves), and throughput (env step rates, IK, twins, DTW). Every row names its command and
seeds. What was tried and lost lives in the lab log, ``docs/lab.md``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
PAGE = ROOT / "BENCHMARKS.md"
MAX_LINES = 400


def _load(name: str) -> dict | None:
    path = RESULTS / name
    return json.loads(path.read_text()) if path.exists() else None


def _k(steps: float | None) -> str:
    return "–" if steps is None else f"{steps / 1000:.0f} k"


def _num(v: float | None, digits: int = 3) -> str:
    return "–" if v is None else f"{v:.{digits}f}"


def _steps_to(curve: list, level: float) -> float | None:
    return next((x for x, y in curve if y >= level), None)


def _transfer_section() -> list[str]:
    from tbc.recipes import RECIPES

    out = ["## Transfer recipes", "",
           "Student and teacher as in the recipe's name; zero-shot success over held-out seeds (9 000 000+), at the "
           "last step / at any step, by protocol: *open-loop* (the thesis: the teacher runs its own episode) or "
           "*coupled* (the teacher sees the student's simulator: `retry`, `sync_object`). TBC steps include the "
           "demos' student steps; the ratio is TBC's median steps to 0.9 over scratch's on the same seeds. Each "
           "recipe runs end to end with `python examples/transfer.py --recipe <name>`; its settings and evidence: "
           "`tbc.recipes` (docs: *Recipes*).", "",
           "| recipe | zero-shot (protocol) | demos kept | TBC / scratch steps to 0.9 (median) | ratio | recorded in |",
           "|---|---|---|---|---|---|"]
    for name, r in sorted(RECIPES.items()):
        f = r.evidence.figures
        zs = f"{_num(f.get('zero_shot_success_last'))} / {_num(f.get('zero_shot_success_any'))} ({r.translation.protocol})"
        if "zero_shot_open_loop_success_last" in f:
            zs += f"; {_num(f['zero_shot_open_loop_success_last'])} (open-loop)"
        demos = f"{f['demos_kept']:.0f} of {f['demo_attempts']:.0f}" if "demos_kept" in f else "–"
        steps = "–"
        if "steps_to_0.9/tbc/median" in f:
            steps = f"{_k(f['steps_to_0.9/tbc/median'])} / {_k(f.get('steps_to_0.9/scratch/median'))}"
        out.append(f"| `{name}` | {zs} | {demos} | {steps} | {_num(f.get('ratio_steps_to_0.9'))} | "
                   f"{', '.join(f'`{x}`' for x in r.evidence.results)} |")
    out += ["", "Seeds and how each figure was made:", ""]
    for name, r in sorted(RECIPES.items()):
        out.append(f"- `{name}`: {r.evidence.seeds}. {r.evidence.note}.")
    out += [""]
    rep = _load("recipes.json")
    out += ["### Reproduced end to end by the one command (`results/recipes.json`)", ""]
    if rep is None:
        out += ["No reproduction recorded yet.", ""]
        return out
    m = rep["metrics"]
    names = sorted({k.split("/")[0] + "/" + k.split("/")[1] for k in m if k.count("/") >= 2})
    out += [f"Collected by `python benchmarks/recipes.py <run folders>`; machine: {rep['machine']}; date "
            f"{rep['date'][:10]}. Each row's run: its command, from an empty folder.", "",
            "| recipe | zero-shot last / any (protocol) | demos kept | TBC / scratch steps to 0.9 (median) | ratio | "
            "minutes | command |", "|---|---|---|---|---|---|---|"]
    for name in names:
        def g(key: str, name: str = name) -> float | None:
            return m.get(f"{name}/{key}")

        zs = "; ".join(f"{_num(g(f'zero_shot/{p}/success_last'))} / {_num(g(f'zero_shot/{p}/success_any'))} ({p})"
                       for p in ("coupled", "open-loop") if g(f"zero_shot/{p}/success_last") is not None)
        run = rep.get("runs", {}).get(name, {})
        cmd = f"python examples/transfer.py --recipe {name}"
        if run.get("scale", 1.0) != 1.0:
            cmd += f" --scale {run['scale']:g}"
        if run.get("until", "training") != "training":
            cmd += f" --until {run['until']}"
        if run.get("seeds"):
            cmd += " --seeds " + " ".join(map(str, run["seeds"]))
        demos = f"{g('demos_kept'):.0f} of {g('demo_attempts'):.0f}" if g("demos_kept") is not None else "–"
        out.append(f"| `{name}` | {zs or '–'} | {demos} | {_k(g('steps_to_0.9/tbc/median'))} / "
                   f"{_k(g('steps_to_0.9/scratch/median'))} | {_num(g('ratio_steps_to_0.9'))} | {_num(g('minutes'), 1)} | "
                   f"`{cmd}` |")
    out += ["", f"Seeds: {rep.get('seeds_note', rep['seeds'])}.", ""]
    return out


def _demo_section() -> list[str]:
    q = _load("quick_pipeline.json")
    out = ["## `make demo`", ""]
    if q is None:
        return out + ["Not measured yet.", ""]
    m = q["metrics"]
    return out + [
        f"Fetch teaches YuMi (4-D) Pick & Place zero-shot: the recipe `{q.get('recipe')}` at 1/10 scale "
        f"({m['twins']:.0f} twins), through the zero-shot stage, from an empty folder, after the install.", "",
        "| minutes | zero-shot success, last / any step | held-out episodes | protocol |", "|---|---|---|---|",
        f"| {m['minutes']:.1f} | {m['zero_shot_success_last']:.3f} / {m['zero_shot_success_any']:.3f} | "
        f"{m['zero_shot_episodes']:.0f} | {q.get('protocol')} |", "",
        f"Command: `make demo` (timed by `python benchmarks/quick_pipeline.py`); machine: {q['machine']}; "
        f"date {q['date'][:10]}.", ""]


def _scratch_section() -> list[str]:
    from tbc.recipes import SCRATCH_RECIPES

    out = ["## The RL engine: DDPG + HER from scratch", "",
           "Steps to 0.9 success (100 evaluation episodes every 10 k steps) per seed of each scratch recipe, read "
           "from its learning curves; '–' where a seed did not reach 0.9 within its budget. Command: "
           "`python examples/train_from_scratch.py --recipe <name> --seed <k>`.", "",
           "| recipe | env | seeds | steps to 0.9 per seed | median | curves |", "|---|---|---|---|---|---|"]
    for name, r in sorted(SCRATCH_RECIPES.items()):
        file, label = r.curves.split(":", 1)
        doc = _load(file) or {"curves": {}}
        runs = {int(k.rsplit("/seed", 1)[1]): v for k, v in doc["curves"].items() if k.rsplit("/seed", 1)[0] == label}
        seeds = sorted(runs)
        steps = [_steps_to(runs[s], 0.9) for s in seeds]
        med = statistics.median(steps) if steps and None not in steps else None
        out.append(f"| `{name}` | `{r.env_id}` | {', '.join(map(str, seeds))} | {' / '.join(_k(s) for s in steps)} | "
                   f"{_k(med)} | `{file}`: `{label}` |")
    return out + [""]


def _throughput_section() -> list[str]:
    out = ["## Throughput", ""]
    for name, what in (("env_speed.json", "Fetch envs"), ("yumi_speed.json", "YuMi envs"),
                       ("hand_speed.json", "Shadow Hand envs")):
        d = _load(name)
        if d is None:
            continue
        ref = next(k for k in d["metrics"] if k.startswith("steps_per_s/") and not k.startswith("steps_per_s/tbc/"))
        out += [f"{what}, random-action steps per second against gymnasium-robotics' `{ref.split('/', 1)[1]}` "
                f"measured in the same rounds (`{d['command']}`; {d['machine']}):", "",
                "| env | steps / s | ratio to the reference |", "|---|---|---|"]
        for k, v in d["metrics"].items():
            if k.startswith("steps_per_s/tbc/"):
                env = k.split("/", 1)[1]
                out.append(f"| `{env}` | {v:.0f} | {d['metrics'].get(f'ratio_vs_reference/{env}', float('nan')):.2f} |")
        out.append("")
    rows = []
    twins = _load("twins.json")
    if twins:
        for k, v in twins["metrics"].items():
            if k.endswith("/seconds_per_5000"):
                pair = k.split("/")[0]
                rows.append((f"5 000 twins `{pair}`, 2 workers", f"{v:.0f} s (rejection "
                             f"{twins['metrics'][f'{pair}/rejection_rate']})",
                             f"python benchmarks/twins.py --pairs {pair} --episodes 5000 --workers 2"))
    dtw = _load("dtw.json")
    if dtw:
        rows.append((f"DTW realignment of {dtw['metrics']['pairs']} pairs", f"{dtw['metrics']['seconds_total']:.2f} s",
                     dtw["command"]))
    ik = _load("ik.json")
    if ik:
        rows.append(("batched IK, YuMi left / right arm", f"{ik['metrics']['l/ms_per_call']:.0f} / "
                     f"{ik['metrics']['r/ms_per_call']:.0f} ms per call", ik["command"]))
    if rows:
        out += ["| what | time | command |", "|---|---|---|"] + [f"| {a} | {b} | `{c}` |" for a, b, c in rows]
        if twins:
            out += ["", f"(`twins.json` merges its pairs; the run that wrote it last: `{twins['command']}`.)"]
        out += [""]
    return out


def render() -> str:
    """The results page as text."""
    lines = ["# Results", "",
             "Generated by `python benchmarks/report.py` from `benchmarks/results/*.json` and the recipes "
             "(`tbc.recipes`); do not edit by hand. What was tried, what lost and by how much: the lab log, "
             "`docs/lab.md`. Every figure's file records its command, date, machine and seeds; comparisons are "
             "ratios against a baseline measured in the same run.", ""]
    for section in (_transfer_section, _demo_section, _scratch_section, _throughput_section):
        lines += section()
    return "\n".join(lines).rstrip() + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check that BENCHMARKS.md is current")
    args = parser.parse_args()
    text = render()
    n = text.count("\n")
    if n > MAX_LINES:
        print(f"the results page has {n} lines, more than {MAX_LINES}", file=sys.stderr)
        return 1
    if args.check:
        if not PAGE.exists() or PAGE.read_text() != text:
            print("BENCHMARKS.md is not current: run python benchmarks/report.py", file=sys.stderr)
            return 1
        return 0
    tmp = PAGE.with_name(PAGE.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(PAGE)
    print(f"wrote {PAGE} ({n} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
