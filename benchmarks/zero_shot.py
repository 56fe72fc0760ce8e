"""Zero-shot transfer: teacher on the target task, cross-decoded, tracked by the student.

Twin dataset (proxy task Pick & Place) -> shared space -> success of translated episodes on held-out seeds.

Usage: python benchmarks/zero_shot.py [--twins 5000] [--cycles 1] [--epochs 80] [--episodes 300] [--workers 2]
Writes ``benchmarks/results/zero_shot.json``: ``<teacher>_to_<student>/<task>/success_last`` and
``/success_any`` (lower-case robot and task names), plus the AE's validation history.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from _common import add_translation_arguments, translation_from_args, write_result

import tbc

RUNS = Path(__file__).resolve().parent.parent / "runs" / "zero_shot"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teacher", default="Fetch")
    parser.add_argument("--student", default="YumiConstrained")
    parser.add_argument("--tasks", nargs="*", default=["Push", "PickAndPlace"])
    parser.add_argument("--twins", type=int, default=5000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cycles", type=int, default=1)
    parser.add_argument("--epochs", type=int, default=80)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    add_translation_arguments(parser)
    parser.add_argument("--eval-seed", type=int, default=9_000_000,
                        help="first translated episode seed (9 000 000+: held out; 8 000 000+: tuning)")
    parser.add_argument("--teacher-start", type=float, nargs=2, default=None, metavar=("LOW", "HIGH"),
                        help="Fetch teacher start heights sampled per twin episode (robot_kwargs start_height)")
    parser.add_argument("--via-prob", type=float, default=0.0,
                        help="share of twin episodes that first visit a random via point beside the object")
    parser.add_argument("--via-body", choices=("default", "pusher"), default="default",
                        help="which body of each teacher visits the via points (tbc.teachers.ScriptedTeacher)")
    parser.add_argument("--touch-prob", type=float, default=0.0,
                        help="share of twin episodes that first touch the table at a random point (button presses)")
    parser.add_argument("--initial-alignment", choices=("linear", "phases"), default="linear",
                        help="pairs of the first autoencoder cycle: linear time alignment, or anchored where both "
                             "teachers enter the same phase (tbc.alignment.phase_path)")
    parser.add_argument("--hidden", type=int, nargs="+", default=[60, 60], help="autoencoder hidden widths")
    parser.add_argument("--latent", type=int, default=15, help="shared latent size")
    parser.add_argument("--lambda-cross", type=float, default=0.0,
                        help="weight of the cross-reconstruction loss (SharedSpaceConfig.lambda_cross; 0: the thesis)")
    parser.add_argument("--name", default="zero_shot", help="results/<name>.json")
    args = parser.parse_args()
    translation = translation_from_args(parser, args)
    tbc.limit_threads(1)
    from tbc.data import TwinConfig, generate_twins
    from tbc.models import SharedSpaceConfig
    from tbc.pipeline import build_translator, fit_shared_space

    pair = f"{args.teacher.lower()}_to_{args.student.lower()}"
    suffix, teacher_kwargs = "", {}
    if args.teacher_start is not None:
        suffix = f"_start{args.teacher_start[0]:g}-{args.teacher_start[1]:g}"
        teacher_kwargs = {"robot_kwargs": {"start_height": list(args.teacher_start)}}
    if args.via_prob:
        suffix += f"_via{args.via_prob:g}" + ("" if args.via_body == "default" else f"_{args.via_body}")
    if args.touch_prob:
        suffix += f"_touch{args.touch_prob:g}"
    if args.twins != 5000:  # the size keeps the plain folder names
        suffix += f"_n{args.twins}"
    root = RUNS / (pair + suffix)
    twins_dir = RUNS.parent / "twins" / (pair + suffix)  # made by benchmarks/twins.py; resumed or generated here
    twins = generate_twins(TwinConfig(f"tbc/{args.teacher}PickAndPlace-v0", f"tbc/{args.student}PickAndPlace-v0",
                                      n_episodes=args.twins, seed=args.seed, workers=args.workers, chunk_size=50,
                                      teacher_kwargs=teacher_kwargs, via_prob=args.via_prob, via_body=args.via_body,
                                      touch_prob=args.touch_prob),
                           twins_dir)
    cfg = SharedSpaceConfig(cycles=args.cycles, epochs_per_cycle=args.epochs, lr=args.lr, seed=args.seed,
                            hidden=tuple(args.hidden), latent_dim=args.latent,
                            initial_alignment=args.initial_alignment, lambda_cross=args.lambda_cross)
    root.mkdir(parents=True, exist_ok=True)
    arch = "" if (args.hidden, args.latent) == ([60, 60], 15) else \
        f"_h{'-'.join(map(str, args.hidden))}_z{args.latent}"
    arch += "" if args.initial_alignment == "linear" else f"_{args.initial_alignment}"
    arch += f"_x{args.lambda_cross:g}" if args.lambda_cross else ""
    model_path = root / f"ae_c{args.cycles}_e{args.epochs}_lr{args.lr:g}_s{args.seed}{arch}.pt"
    if model_path.exists():  # same twins and settings: reuse the trained model and its history
        from tbc.models import PairedAutoencoder

        model = PairedAutoencoder.load(model_path)
        history = json.loads(Path(str(model_path) + ".history.json").read_text())
    else:
        res = fit_shared_space(twins, cfg, out_path=model_path)
        model, history = res.model, res.history
    metrics = {f"{pair}/twin_rejection_rate": round(twins.meta["rejection_rate"], 4)}
    # the press options act on the button task only (the other tasks have no parked object and no press);
    # --blocked-phases on every task (the Translator refuses phases its teacher does not have)
    press = ("parked_at_start", "press_dwell", "press_lift")
    for task in args.tasks:
        options = {k: v for k, v in translation.options().items() if task == "PickAndPlaceButton" or k not in press}
        tr = build_translator(*translation.ids(args.teacher, args.student, task), model, **options)
        zs = tr.zero_shot(range(args.eval_seed, args.eval_seed + args.episodes))
        key = task.lower() if translation.teacher_task in (None, task) else f"{task.lower()}_by_{translation.teacher_task.lower()}"
        metrics[f"{pair}/{key}/success_last"] = zs["success"]
        metrics[f"{pair}/{key}/success_any"] = zs["success_any"]
        metrics[f"{pair}/{key}/min_grip_object_distance"] = round(zs["min_grip_object_distance"], 4)
        print(task, zs, flush=True)
    write_result(args.name, seeds=[args.seed], metrics=metrics,
                 extra={"twins": args.twins, "shared_space": json.loads(json.dumps(dataclasses.asdict(cfg), default=str)),
                        "tracking_gain": tr.tracker.gain, "teacher_kwargs": teacher_kwargs,
                        "via_prob": args.via_prob, "via_body": args.via_body, "touch_prob": args.touch_prob, "model": str(model_path), **translation.to_dict(),
                        "history": json.loads(json.dumps(history, default=float)), "episodes": args.episodes})


if __name__ == "__main__":
    main()
