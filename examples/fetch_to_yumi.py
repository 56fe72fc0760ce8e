"""The whole TBC pipeline: twins -> shared space -> zero-shot transfer -> demos -> TBC vs scratch.

Usage:
    python examples/fetch_to_yumi.py --quick --out runs/fetch_to_yumi      # a few minutes on a laptop CPU
    python examples/fetch_to_yumi.py --out runs/fetch_to_yumi_full         # the thesis-scale preset

Every stage writes its result to ``--out`` and is skipped when that result exists, so an interrupted run
resumes at the stage it was in (the trainings resume from their checkpoints). ``--teacher``/``--student``
choose the robots (proxy task Pick & Place, target task ``--task``).
Outputs: ``twins/``, ``shared_space.pt``, ``zero_shot.json``, ``demos.pt``, ``tbc/``, ``scratch/``,
``summary.json`` and ``comparison.png``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import tbc

PRESETS = {
    "smoke": {"twins": 20, "cycles": 1, "epochs": 30, "lr": 1e-3, "demos": 1, "frames": 200, "eval_every": 100,
              "eval_episodes": 2, "zero_shot_episodes": 2, "pretrain": 20},
    "quick": {"twins": 60, "cycles": 2, "epochs": 30, "lr": 1e-3, "demos": 5, "frames": 3_000, "eval_every": 1_500,
              "eval_episodes": 10, "zero_shot_episodes": 10, "pretrain": 200},
    "full": {"twins": 5_000, "cycles": 12, "epochs": 80, "lr": 1e-4, "demos": 100, "frames": 1_000_000,
             "eval_every": 20_000, "eval_episodes": 100, "zero_shot_episodes": 300, "pretrain": 3000},
}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teacher", default="Fetch", help="teacher robot name")
    parser.add_argument("--student", default="YumiConstrained", help="student robot name")
    parser.add_argument("--task", default="Push", help="target task name (e.g. Push, PushSphere)")
    parser.add_argument("--quick", action="store_true", help="small preset (what `make demo` runs)")
    parser.add_argument("--preset", choices=sorted(PRESETS), default=None, help="overrides --quick")
    parser.add_argument("--out", type=Path, default=Path("runs/fetch_to_yumi"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--via-prob", type=float, default=None,
                        help="share of twin episodes with a via point beside the object (default: 0.5 for a Push "
                             "target task with Fetch, where it nearly tripled zero-shot success, else 0; with the "
                             "Shadow Hand they halved it on tuning seeds)")
    parser.add_argument("--touch-prob", type=float, default=None,
                        help="share of twin episodes that first touch the table (default: 0.3 for the button task, "
                             "where the translated press needs each robot's contact height, else 0)")
    parser.add_argument("--anchor", action="store_true",
                        help="object-anchored translation: the student aims at the teacher's real object plus the "
                             "decoded gripper-object offset (tbc.pipeline.Translator)")
    parser.add_argument("--hold", action="store_true",
                        help="the student keeps its targets while the teacher is in its 'hold' phase instead of "
                             "following it as it backs off (tbc.pipeline.Translator)")
    parser.add_argument("--teacher-task", default=None,
                        help="the teacher's own task that demonstrates the target task's starts and goals "
                             "(default: --task; e.g. PickAndPlace for Push: Fetch's Push env blocks its fingers, "
                             "its Pick & Place env carries the box to the same table goal)")
    parser.add_argument("--squeeze-below", type=float, default=None,
                        help="YuMi tracker: command a firm grasp whenever the decoded gap is below this (m); "
                             "0.085 for tasks that carry the object")
    args = parser.parse_args(argv)
    if args.squeeze_below is not None and not args.squeeze_below > 0:
        parser.error(f"--squeeze-below must be > 0, got {args.squeeze_below}")
    if args.via_prob is None:
        args.via_prob = 0.5 if args.task.startswith("Push") and not any(
            r.startswith("Hand") for r in (args.teacher, args.student)) else 0.0
    button = args.task == "PickAndPlaceButton"
    if args.touch_prob is None:
        args.touch_prob = 0.3 if button else 0.0
    # the button task's translation (BENCHMARKS.md, "Translating the button press"): the parked object shown
    # at its start pose, a longer press, a lift off the button, and the blocked part of the press command
    press = {"parked_at_start": True, "press_dwell": 6, "press_lift": 0.1, "blocked_phases": ("press",)} if button else {}
    tbc.limit_threads(1)
    from tbc.data import TwinConfig, generate_twins
    from tbc.envs import ENV_IDS
    from tbc.models import PairedAutoencoder, SharedSpaceConfig
    from tbc.pipeline import (
        DemoSet,
        build_translator,
        fit_shared_space,
        generate_demos,
        tbc_config,
        train_tbc,
    )
    from tbc.training import DDPGConfig, train_ddpg

    p = PRESETS[args.preset or ("quick" if args.quick else "full")]
    ids = {name: f"tbc/{robot}{task}-v0" for name, robot, task in (
        ("proxy_teacher", args.teacher, "PickAndPlace"), ("proxy_student", args.student, "PickAndPlace"),
        ("target_teacher", args.teacher, args.teacher_task or args.task), ("target_student", args.student, args.task))}
    missing = [i for i in ids.values() if i not in ENV_IDS]
    if missing:
        parser.error(f"unknown env ids {missing}; valid: {list(ENV_IDS)}")
    out = args.out
    out.mkdir(parents=True, exist_ok=True)

    print("[1/6] twin dataset")
    twins = generate_twins(TwinConfig(ids["proxy_teacher"], ids["proxy_student"], n_episodes=p["twins"],
                                      seed=args.seed, chunk_size=min(50, p["twins"]), via_prob=args.via_prob,
                                      touch_prob=args.touch_prob),
                           out / "twins")
    print(f"      {len(twins)} episodes, rejection rate {twins.meta['rejection_rate']:.2f}")

    print("[2/6] shared space")
    model_path = out / "shared_space.pt"
    if model_path.exists():
        model = PairedAutoencoder.load(model_path)
    else:
        cfg = SharedSpaceConfig(cycles=p["cycles"], epochs_per_cycle=p["epochs"], lr=p["lr"], seed=args.seed)
        model = fit_shared_space(twins, cfg, out_path=model_path).model

    print("[3/6] zero-shot transfer")
    translator = build_translator(ids["target_teacher"], ids["target_student"], model, anchor=args.anchor,
                                  hold=args.hold, squeeze_below=args.squeeze_below, **press)
    translation = {"anchor": args.anchor, "hold": args.hold, "squeeze_below": args.squeeze_below,
                   "teacher_task": args.teacher_task or args.task,
                   **{k: list(v) if isinstance(v, tuple) else v for k, v in press.items()}}
    zs_path = out / "zero_shot.json"
    if zs_path.exists():
        zero_shot = json.loads(zs_path.read_text())
        defaults = {"anchor": False, "hold": False, "squeeze_below": None, "teacher_task": args.task,
                    "parked_at_start": False, "press_dwell": 0, "press_lift": 0.0, "blocked_phases": []}
        for name, value in translation.items():  # the demos of this folder came from another translation
            if zero_shot.get(name, defaults[name]) != value:
                parser.error(f"{out} was made with {name}={zero_shot.get(name, defaults[name])}; use another --out")
    else:
        zero_shot = translator.zero_shot(range(2_000_000, 2_000_000 + p["zero_shot_episodes"]))
        zero_shot.update(translation)
        zs_path.write_text(json.dumps(zero_shot, indent=2))
    print(f"      zero-shot success {zero_shot['success']:.2f}")

    print("[4/6] translated demos")
    demo_path = out / "demos.pt"
    if demo_path.exists():
        demos = DemoSet.load(demo_path)
    else:
        demos = generate_demos(translator, p["demos"], seed=3_000_000, max_attempts=50 * p["demos"])
        demos.save(demo_path)
    print(f"      {demos.episodes} demos from {demos.attempts} episodes ({demos.student_steps} student steps)")

    common = {"seed": args.seed, "eval_every": p["eval_every"], "eval_episodes": p["eval_episodes"],
              "checkpoint_every": p["eval_every"]}
    print("[5/6] TBC (BC pre-training, then DDPG + HER + annealed BC from the translated demos)")
    tbc_cfg = tbc_config(ids["target_student"], total_frames=p["frames"], demo_batch_size=128,
                         pretrain_updates=p["pretrain"], **common)
    tbc_run = train_tbc(tbc_cfg, demos, out / "tbc")
    print("[6/6] DDPG + HER from scratch on the same env and seed")
    scratch = train_ddpg(DDPGConfig.from_dict({"env_id": ids["target_student"], **common,
                                               "total_frames": p["frames"] + demos.student_steps}), out / "scratch")
    summary = {"ids": ids, "twins": len(twins), "twin_rejection_rate": twins.meta["rejection_rate"],
               "zero_shot": zero_shot, "demos": {"episodes": demos.episodes, "attempts": demos.attempts,
                                                 "student_steps": demos.student_steps},
               "tbc_curve": tbc_run.curve, "scratch_curve": scratch.curve}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    _plot(summary, out / "comparison.png", title=ids["target_student"])
    print(f"done: TBC final {tbc_run.curve[-1][1]:.2f}, scratch final {scratch.curve[-1][1]:.2f}; see {out}")
    return summary


def _plot(summary: dict, path: Path, *, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.4))
    for label, key in (("TBC (demo steps included)", "tbc_curve"), ("from scratch", "scratch_curve")):
        if summary[key]:
            x, y = zip(*summary[key], strict=True)
            ax.plot(x, y, marker=".", label=label)
    ax.set_xlabel("student env steps")
    ax.set_ylabel("success")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(title)
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
