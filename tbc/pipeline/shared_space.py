"""Fit the shared feature space from a twin dataset (teacher = robot a, student = robot b)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from tbc.data import TwinDataset
from tbc.models.shared_space import SharedSpaceConfig, SharedSpaceResult, train_shared_space

__all__ = ["fit_shared_space", "twin_phase_paths"]


def fit_shared_space(dataset: TwinDataset | str | Path, config: SharedSpaceConfig | None = None, *,
                     out_path: str | Path | None = None, select_fn: Any = None,
                     checkpoint_path: str | Path | None = None, progress: bool = True) -> SharedSpaceResult:
    """Train the paired autoencoders on a twin dataset's ``observation ⊕ desired_goal`` features.

    The model's layout records both robots and feature sizes, so loading it later checks them. The robots'
    object-offset slices (:func:`tbc.envs.registry.object_offset_slice`) go to :func:`train_shared_space`
    for ``config.offset_weight``.

    With ``out_path`` the training is resumable: a checkpoint ``<out_path>.ckpt`` (or ``checkpoint_path``)
    is written after every cycle, a killed run called again with the same arguments continues at the
    first unfinished cycle and ends with bit-identical weights, and the checkpoint is deleted once the
    model is saved.

    Args:
        dataset: A :class:`~tbc.data.TwinDataset` or its folder.
        config: Shared-space training settings.
        out_path: Where to save the best model (atomic write); also writes ``<out_path>.history.json``.
        select_fn: ``model -> score`` used to pick the best cycle (e.g. zero-shot success).
        checkpoint_path: Per-cycle checkpoint (default ``<out_path>.ckpt`` when ``out_path`` is given,
            else none).
        progress: Show progress bars.

    Example:
        >>> import tempfile
        >>> from tbc.data import TwinConfig, generate_twins
        >>> from tbc.models import SharedSpaceConfig
        >>> from tbc.pipeline import fit_shared_space
        >>> ds = generate_twins(TwinConfig("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0",
        ...                                n_episodes=5, chunk_size=5), tempfile.mkdtemp(), progress=False)
        >>> res = fit_shared_space(ds, SharedSpaceConfig(cycles=1, epochs_per_cycle=1), progress=False)
        >>> res.model.layout["robot_a"], res.model.n_a
        ('Fetch', 28)
    """
    ds = dataset if isinstance(dataset, TwinDataset) else TwinDataset.load(dataset)
    eps_a, eps_b = ds.features("teacher"), ds.features("student")
    robots = ds.meta["robots"]
    layout = {
        "robot_a": robots["teacher"]["robot"],
        "features_a": [["observation", robots["teacher"]["observation_dim"]], ["desired_goal", 3]],
        "robot_b": robots["student"]["robot"],
        "features_b": [["observation", robots["student"]["observation_dim"]], ["desired_goal", 3]],
    }
    history = None if out_path is None else Path(str(out_path) + ".history.json")
    if checkpoint_path is None and out_path is not None:
        checkpoint_path = Path(str(out_path) + ".ckpt")
    paths = None
    if config is not None and config.initial_alignment == "phases":
        paths = twin_phase_paths(ds)
    from tbc.envs.registry import object_offset_slice

    slices = (object_offset_slice(robots["teacher"]["robot"]), object_offset_slice(robots["student"]["robot"]))
    res = train_shared_space(eps_a, eps_b, config, layout=layout, select_fn=select_fn, history_path=history,
                             checkpoint_path=checkpoint_path, progress=progress, initial_paths=paths,
                             offset_slices=slices)
    if out_path is not None:
        res.model.save(out_path)
        if checkpoint_path is not None:
            Path(checkpoint_path).unlink(missing_ok=True)
    return res


def twin_phase_paths(dataset: TwinDataset) -> list[np.ndarray]:
    """Phase-anchored warping paths (:func:`tbc.alignment.phase_path`) of every twin pair of a dataset.

    The phase names are those of the scripted teachers that made the dataset (``make_teacher`` of each
    role's env id).

    Example:
        >>> import tempfile
        >>> from tbc.data import TwinConfig, generate_twins
        >>> from tbc.pipeline.shared_space import twin_phase_paths
        >>> ds = generate_twins(TwinConfig("tbc/FetchPickAndPlace-v0", "tbc/YumiConstrainedPickAndPlace-v0",
        ...                                n_episodes=2, chunk_size=2), tempfile.mkdtemp(), progress=False)
        >>> [p[-1].tolist() for p in twin_phase_paths(ds)]
        [[50, 50], [50, 50]]
    """
    import gymnasium as gym

    import tbc.envs  # noqa: F401
    from tbc.alignment import phase_path
    from tbc.teachers import make_teacher

    names = {role: make_teacher(gym.make(dataset.meta["robots"][role]["env_id"])).phases
             for role in ("teacher", "student")}
    lengths = {role: dataset.data[role, "length"].numpy() for role in ("teacher", "student")}
    phases = {role: dataset.data[role, "phase"].numpy() for role in ("teacher", "student")}
    # ``length`` counts the stored steps (observations), as in :meth:`TwinDataset.features`
    return [phase_path(phases["teacher"][i, : lengths["teacher"][i]], names["teacher"],
                       phases["student"][i, : lengths["student"][i]], names["student"])
            for i in range(len(dataset))]
