"""Zero-shot transfer with an ensemble of independently initialised shared-space models.

Trains ``--members`` restarts of the same recipe on the same twins (``SharedSpaceConfig(realign=False)``:
every restart trains on the linear alignment from its own initialisation; restart ``k`` is the same model
as cycle ``k`` of ``benchmarks/shared_space_cycles.py --no-realign`` with the same seed and settings), saves
each, and scores the :class:`tbc.models.PairedAutoencoderEnsemble` of the first ``k`` members (mean of
their cross-decoded student states) by zero-shot success on the validation seeds (8 000 000+) and on the
held-out seeds (9 000 000+); ``--pick i j ...`` scores the ensemble of chosen members, e.g. those best
on validation (a rerun reuses the saved members).

Usage: python benchmarks/shared_space_ensemble.py --twins runs/twins/fetch_to_yumiconstrained --members 3 \
           --tasks PickAndPlace --name ensemble_pnp
With ``--models a.pt b.pt ...`` the members are those saved models instead (e.g. the ``_cycle<k>.pt`` files
of ``benchmarks/shared_space_cycles.py --no-realign``) and nothing is trained. With ``--from-results r1 r2 ...
--top K`` they are the ``K`` restarts ranked best on validation in those ``shared_space_cycles.py`` result
files (``results/<r>.json``; each restart's ``_cycle<k>.pt`` beside the run's model), best first, so
``--sizes 1 2 ... K`` scores the ensembles of the top 1, 2, ... K.
Writes ``benchmarks/results/<name>.json``; trained members go to
``runs/zero_shot/<twins>_members_e<epochs>_s<seed>/member<k>.pt``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from _common import add_translation_arguments, translation_from_args, write_result

import tbc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--twins", type=Path, required=True)
    parser.add_argument("--teacher", default="Fetch")
    parser.add_argument("--student", default="YumiConstrained")
    parser.add_argument("--tasks", nargs="+", default=["PickAndPlace"])
    parser.add_argument("--members", type=int, default=3)
    parser.add_argument("--models", type=Path, nargs="+", default=None,
                        help="saved models to use as the members (no training; sets --members to their count)")
    parser.add_argument("--from-results", nargs="+", default=None, metavar="NAME",
                        help="shared_space_cycles.py result names (results/<name>.json) whose restarts to rank by "
                             "validation success; the best --top of them become the members")
    parser.add_argument("--top", type=int, default=4, help="members taken with --from-results")
    parser.add_argument("--sizes", type=int, nargs="*", default=None,
                        help="ensemble sizes to score (default: only --members; empty: none)")
    parser.add_argument("--pick", type=int, nargs="*", default=None,
                        help="also score the ensemble of exactly these member indices (e.g. the best by validation)")
    parser.add_argument("--epochs", type=int, default=40)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--val-episodes", type=int, default=60)
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--val-only", action="store_true",
                        help="score the validation seeds only (choose on them before spending held-out seeds)")
    parser.add_argument("--name", default="shared_space_ensemble")
    add_translation_arguments(parser)
    args = parser.parse_args()
    translation = translation_from_args(parser, args)
    ranking: list[tuple[float, str]] = []
    if args.from_results is not None:
        if args.models is not None:
            parser.error("--models and --from-results exclude each other")
        try:
            ranking = rank_restarts(args.from_results, args.tasks)
        except (FileNotFoundError, ValueError) as err:
            parser.error(f"--from-results: {err}")
        if not 1 <= args.top <= len(ranking):
            parser.error(f"--top must be in [1, {len(ranking)}] (the restarts found), got {args.top}")
        ranking = ranking[: args.top]
        args.models = [Path(path) for _, path in ranking]
    if args.models is not None:
        missing = [str(p) for p in args.models if not p.is_file()]
        if missing:
            parser.error(f"--models: no such model files {missing}")
        args.members = len(args.models)
    sizes = [args.members] if args.sizes is None else args.sizes
    if args.members < 1 or any(not 1 <= k <= args.members for k in sizes):
        parser.error(f"--members must be >= 1 and every --sizes entry in [1, {args.members}], got "
                     f"{args.members} and {sizes}")
    if args.pick is not None and (not args.pick or any(not 0 <= i < args.members for i in args.pick)):
        parser.error(f"--pick needs member indices in [0, {args.members}), got {args.pick}")
    tbc.limit_threads(1)
    from tbc.data import TwinDataset
    from tbc.models import PairedAutoencoder, PairedAutoencoderEnsemble, SharedSpaceConfig
    from tbc.pipeline import build_translator, fit_shared_space

    folder = args.twins.parent.parent / "zero_shot" / f"{args.twins.name}_members_e{args.epochs}_s{args.seed}"
    paths = list(args.models) if args.models else [folder / f"member{k}.pt" for k in range(args.members)]
    cfg = SharedSpaceConfig(cycles=args.members, epochs_per_cycle=args.epochs, lr=args.lr, seed=args.seed,
                            realign=False)
    if not all(p.exists() for p in paths):
        folder.mkdir(parents=True, exist_ok=True)
        saved: list[int] = []

        def save_member(model) -> float:  # every restart is kept; the "best" choice is not used
            model.save(paths[len(saved)])
            saved.append(len(saved))
            return 0.0

        fit_shared_space(TwinDataset.load(args.twins), cfg, select_fn=save_member)
    members = [PairedAutoencoder.load(p) for p in paths]

    pair = f"{args.teacher.lower()}_to_{args.student.lower()}"
    metrics: dict[str, float] = {}
    subsets = {f"ensemble{k}": list(range(k)) for k in sizes}
    if args.pick:
        subsets["pick" + "-".join(map(str, args.pick))] = list(args.pick)
    for label, idx in subsets.items():
        ens = PairedAutoencoderEnsemble([members[i] for i in idx])
        for task in args.tasks:
            tr = build_translator(*translation.ids(args.teacher, args.student, task), ens, **translation.options())
            splits = (("val", 8_000_000, args.val_episodes), ("test", 9_000_000, args.episodes))
            for split, first, n in splits[:1] if args.val_only else splits:
                zs = tr.zero_shot(range(first, first + n))
                key = f"{label}/{pair}/{task.lower()}"
                metrics[f"{key}/{split}_success_last"] = zs["success"]
                metrics[f"{key}/{split}_success_any"] = zs["success_any"]
                print(f"ensemble {label} (members {idx}), {task}, {split}: {zs}", flush=True)
    write_result(args.name, seeds=[args.seed], metrics=metrics,
                 extra={"twins": str(args.twins), "members": [str(p) for p in paths], "subsets": subsets,
                        "ranked_from": args.from_results, "ranking": [[v, p] for v, p in ranking],
                        **translation.to_dict(), "val_episodes": args.val_episodes,
                        "episodes": 0 if args.val_only else args.episodes,
                        # with --models the members were trained elsewhere: their files hold their settings
                        "shared_space": None if args.models else json.loads(json.dumps(cfg.__dict__, default=str))})


def rank_restarts(names: list[str], tasks: list[str]) -> list[tuple[float, str]]:
    """``(validation success, model path)`` of every restart in ``shared_space_cycles.py`` result files, best first.

    A restart's validation success is the mean over ``tasks`` of its ``cycle<k>/<pair>/<task>/val_success_last``;
    its model is ``<model stem>_cycle<k>.pt`` beside the run's ``model`` (a relative path is taken from the
    working directory, else from the repository root). Ties keep file and cycle order.
    """
    from _common import RESULTS

    out: list[tuple[float, str]] = []
    for name in names:
        path = Path(name) if name.endswith(".json") else RESULTS / f"{name}.json"
        if not path.is_file():
            raise FileNotFoundError(f"no result file {path}")
        data = json.loads(path.read_text())
        model, metrics = Path(data["model"]), data["metrics"]
        if not model.is_absolute() and not model.exists():  # recorded relative to the repository root
            model = RESULTS.parent.parent / model
        found = 0
        for c in range(len(metrics)):
            keys = [k for k in metrics if k.startswith(f"cycle{c}/") for t in tasks
                    if k.endswith(f"/{t.lower()}/val_success_last")]
            if not keys:
                break
            if len(keys) != len(tasks):
                raise ValueError(f"{path}: cycle {c} lacks a validation success for one of the tasks {tasks}")
            member = model.with_name(f"{model.stem}_cycle{c}.pt")
            if not member.is_file():
                raise FileNotFoundError(f"{path}: restart {c}'s model {member} is missing")
            out.append((float(sum(metrics[k] for k in keys) / len(keys)), str(member)))
            found += 1
        if not found:
            raise ValueError(f"{path}: no per-restart validation success (not a shared_space_cycles.py result?)")
    return sorted(out, key=lambda r: -r[0])


if __name__ == "__main__":
    main()
