"""Twin datasets: the same task on a teacher and a student robot, both solved by their scripted teachers.

Episode ``k`` of a run is fully determined by ``seed + k``: the :class:`~tbc.envs.TaskSpec` is sampled from
one env's distribution with that seed, applied to both envs, and both teachers run to the end of their
episodes. An episode is kept only if both succeed. Attempts are processed in chunks that are written to a
temporary folder and committed by rename, so an interrupted run resumes at the first missing chunk and
the final dataset (the first ``n_episodes`` kept episodes in attempt order) is identical to an
uninterrupted run.
"""

from __future__ import annotations

import hashlib
import json
import math
import multiprocessing as mp
import os
import shutil
import sys
import tempfile
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict
from tqdm import tqdm

from tbc._io import atomic_write_text
from tbc._version import __version__

__all__ = ["TwinConfig", "TwinDataset", "generate_twins"]

_FORMAT = "tbc-twins-1"
_BACKENDS = ("pool", "collector", "ray")
_RUNTIME_FIELDS = ("workers", "backend", "ray_address")  # how a dataset is made, not what it holds
_ENV_CACHE: dict[tuple[str, str], dict[str, Any]] = {}


@dataclass(frozen=True)
class TwinConfig:
    """What to generate.

    Args:
        teacher_id: Env id of the teacher robot, e.g. ``"tbc/FetchPickAndPlace-v0"``.
        student_id: Env id of the student robot.
        n_episodes: Number of kept (both successful) twin episodes.
        seed: Base seed; attempt ``k`` uses ``seed + k``.
        chunk_size: Attempts per committed chunk.
        workers: Worker processes (1 = in this process).
        backend: How attempts are spread over the workers: ``"pool"`` (a process pool, the default; for
            their speeds see ``benchmarks/twin_backends.py``), ``"collector"`` (TorchRL collectors:
            one process, or a ``MultiSyncCollector`` for several workers) or ``"ray"`` (TorchRL's Ray
            collector, ``workers`` Ray actors). The dataset is the same with every backend and worker
            count; a run may be resumed with another.
        ray_address: Ray cluster to join with ``backend="ray"`` (``None``: a local Ray instance, or the
            one this process already started with ``ray.init``).
        spec_from: Which env's task distribution specs are sampled from (``"student"`` or ``"teacher"``).
        teacher_noise: Std of action noise added to both teachers (dataset diversity).
        via_prob: Share of twin episodes in which both teachers first visit the same random via point
            low beside the object (see :class:`~tbc.teachers.ScriptedTeacher`): proxy data that also
            covers the gripper-beside-the-object states of pushing.
        touch_prob: Share of twin episodes in which both teachers first touch the table at the same random
            point, each until its own table stops it (see :class:`~tbc.teachers.ScriptedTeacher`): proxy
            data for the contact heights of pressing (the button task).
        via_body: Which body of each teacher visits the via points (``"default"`` or ``"pusher"``, see
            :class:`~tbc.teachers.ScriptedTeacher`).
        max_attempts: Give up after this many attempts (guards against a task nobody solves).
        teacher_kwargs: Keyword arguments of the teacher env (``gym.make(teacher_id, **teacher_kwargs)``),
            e.g. ``{"robot_kwargs": {"start_height": (0.0, 0.2)}}`` for Fetch start heights that cover
            both the grasping and the pushing tasks' starts.
        student_kwargs: Keyword arguments of the student env.

    Example:
        >>> from tbc.data import TwinConfig
        >>> TwinConfig("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0", n_episodes=10).chunk_size
        50
    """

    teacher_id: str
    student_id: str
    n_episodes: int
    seed: int = 0
    chunk_size: int = 50
    workers: int = 1
    spec_from: str = "student"
    teacher_noise: float = 0.0
    via_prob: float = 0.0
    touch_prob: float = 0.0
    via_body: str = "default"
    max_attempts: int | None = None
    teacher_kwargs: dict[str, Any] = field(default_factory=dict)
    student_kwargs: dict[str, Any] = field(default_factory=dict)
    backend: str = "pool"
    ray_address: str | None = None

    def __post_init__(self) -> None:
        for name in ("n_episodes", "chunk_size", "workers"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"TwinConfig.{name} must be a positive int, got {v!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"TwinConfig.seed must be an int >= 0, got {self.seed!r}")
        if isinstance(self.teacher_noise, bool) or not isinstance(self.teacher_noise, (int, float)) \
                or not math.isfinite(self.teacher_noise):
            raise TypeError(f"TwinConfig.teacher_noise must be a finite number, got {self.teacher_noise!r}")
        if isinstance(self.via_prob, bool) or not isinstance(self.via_prob, (int, float)) \
                or not 0.0 <= self.via_prob <= 1.0:
            raise ValueError(f"TwinConfig.via_prob must be a number in [0, 1], got {self.via_prob!r}")
        if self.via_body not in ("default", "pusher"):
            raise ValueError(f"TwinConfig.via_body must be 'default' or 'pusher', got {self.via_body!r}")
        if isinstance(self.touch_prob, bool) or not isinstance(self.touch_prob, (int, float)) \
                or not 0.0 <= self.touch_prob <= 1.0:
            raise ValueError(f"TwinConfig.touch_prob must be a number in [0, 1], got {self.touch_prob!r}")
        if self.max_attempts is not None and (
            isinstance(self.max_attempts, bool) or not isinstance(self.max_attempts, int)
            or self.max_attempts < self.n_episodes
        ):
            raise ValueError(f"TwinConfig.max_attempts must be None or an int >= n_episodes ({self.n_episodes}), "
                             f"got {self.max_attempts!r}")
        import gymnasium as gym

        import tbc.envs  # noqa: F401  (registration)

        for name in ("teacher_id", "student_id"):
            value = getattr(self, name)
            if not isinstance(value, str) or value not in gym.registry:
                raise ValueError(f"TwinConfig.{name}: unknown env id {value!r}; valid tbc ids: {list(tbc.envs.ENV_IDS)}")
        if self.spec_from not in ("student", "teacher"):
            raise ValueError(f"TwinConfig.spec_from must be 'student' or 'teacher', got {self.spec_from!r}")
        if self.teacher_noise < 0:
            raise ValueError(f"TwinConfig.teacher_noise must be >= 0, got {self.teacher_noise!r}")
        for name in ("teacher_kwargs", "student_kwargs"):
            if not isinstance(getattr(self, name), dict):
                raise TypeError(f"TwinConfig.{name} must be a dict, got {getattr(self, name)!r}")
        if self.backend not in _BACKENDS:
            raise ValueError(f"TwinConfig.backend must be one of {_BACKENDS}, got {self.backend!r}")
        if self.ray_address is not None and (self.backend != "ray" or not isinstance(self.ray_address, str)):
            raise ValueError(f"TwinConfig.ray_address must be a str and needs backend='ray', got "
                             f"{self.ray_address!r} with backend={self.backend!r}")

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TwinConfig:
        """Build from a dict, rejecting unknown keys by name."""
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown TwinConfig fields {sorted(unknown)}; known: {sorted(known)}")
        return cls(**data)

    @property
    def attempts_limit(self) -> int:
        return self.max_attempts or 20 * self.n_episodes


def _run_episode(env, teacher, spec) -> dict[str, np.ndarray]:
    obs, _ = env.reset(options={"task": spec})
    rec = {k: [] for k in ("observation", "achieved_goal", "desired_goal", "action", "success", "phase")}
    first, done = True, False
    while not done:
        action = teacher.act(obs, first=first)
        rec["observation"].append(obs["observation"])
        rec["achieved_goal"].append(obs["achieved_goal"])
        rec["desired_goal"].append(obs["desired_goal"])
        rec["phase"].append(int(teacher._phase[0]))
        rec["action"].append(action.astype(np.float32))
        obs, _, term, trunc, info = env.step(action)
        rec["success"].append(float(info["is_success"]))
        first, done = False, term or trunc
    # the final state closes the trajectory (observation count = actions + 1)
    rec["observation"].append(obs["observation"])
    rec["achieved_goal"].append(obs["achieved_goal"])
    rec["desired_goal"].append(obs["desired_goal"])
    rec["phase"].append(int(teacher._phase[0]))
    return {k: np.asarray(v) for k, v in rec.items()}


def _pad(arrays: list[np.ndarray], length: int) -> np.ndarray:
    out = np.zeros((len(arrays), length, *arrays[0].shape[1:]), dtype=arrays[0].dtype)
    for i, a in enumerate(arrays):
        out[i, : len(a)] = a
    return out


def _generate_chunk(config: TwinConfig, chunk: int) -> tuple[TensorDict | None, dict[str, int]]:
    """Run the attempts of one chunk; returns the kept episodes and counts."""
    envs, teachers, sampler = _chunk_setup(config, chunk)
    kept: dict[str, list] = {"teacher": [], "student": []}
    attempts_kept, counts = [], _new_counts()
    start = chunk * config.chunk_size
    for k in range(start, min(start + config.chunk_size, config.attempts_limit)):
        outcome, eps = _attempt(config, envs, teachers, sampler, k)
        _count(counts, outcome)
        if outcome == "kept":
            attempts_kept.append(k)
            for role in envs:
                kept[role].append(eps[role])
    return _pack_chunk(attempts_kept, kept), counts


_OUTCOMES = ("kept", "rejected_spec", "failed_teacher", "failed_student", "failed_both")


def _new_counts() -> dict[str, int]:
    return {"attempts": 0, "kept": 0, "rejected_spec": 0, "failed_teacher": 0, "failed_student": 0}


def _count(counts: dict[str, int], outcome: str) -> None:
    counts["attempts"] += 1
    if outcome == "failed_both":
        counts["failed_teacher"] += 1
        counts["failed_student"] += 1
    else:
        counts[outcome] += 1


def _chunk_setup(config: TwinConfig, chunk: int) -> tuple[dict[str, Any], dict[str, Any], Any]:
    """The (cached) teacher and student envs, the chunk's teachers, and the env that samples specs."""
    from tbc.threads import limit_threads

    limit_threads(1)
    import gymnasium as gym

    import tbc.envs  # noqa: F401
    from tbc.teachers import make_teacher

    key = json.dumps([config.teacher_id, config.student_id, config.teacher_kwargs, config.student_kwargs],
                     sort_keys=True, default=str)
    if key not in _ENV_CACHE:  # compiling a scene costs ~0.3 s: reuse envs across chunks in a process
        _ENV_CACHE.clear()
        _ENV_CACHE[key] = {"teacher": gym.make(config.teacher_id, **config.teacher_kwargs),
                           "student": gym.make(config.student_id, **config.student_kwargs)}
    envs = _ENV_CACHE[key]
    teachers = {k: make_teacher(e, noise=config.teacher_noise, seed=config.seed + chunk,
                                **({"via_prob": config.via_prob} if config.via_prob else {}),
                                **({"touch_prob": config.touch_prob} if config.touch_prob else {}),
                                **({"via_body": config.via_body} if config.via_body != "default" else {}))
                for k, e in envs.items()}
    return envs, teachers, envs[config.spec_from].unwrapped


def _attempt(config: TwinConfig, envs: dict[str, Any], teachers: dict[str, Any], sampler: Any,
             k: int) -> tuple[str, dict[str, dict[str, np.ndarray]] | None]:
    """Attempt ``k``: one of :data:`_OUTCOMES` and, unless the spec was rejected, both episodes."""
    rng = np.random.default_rng(config.seed + k)
    spec = sampler.task.sample_spec(rng, sampler.robot)
    try:
        for e in envs.values():
            e.unwrapped.task.validate_spec(spec, e.unwrapped.robot)
    except ValueError:
        return "rejected_spec", None
    for e in envs.values():  # seed each env deterministically (noise-free physics needs no rng, but be safe)
        e.reset(seed=config.seed + k)
    eps = {role: _run_episode(envs[role], teachers[role], spec) for role in envs}
    ok_t, ok_s = eps["teacher"]["success"][-1] > 0, eps["student"]["success"][-1] > 0
    outcome = "kept" if ok_t and ok_s else "failed_student" if ok_t else "failed_teacher" if ok_s else "failed_both"
    return outcome, eps


def _pack_chunk(attempts_kept: list[int], kept: dict[str, list[dict[str, np.ndarray]]]) -> TensorDict | None:
    """The kept episodes of one chunk as a TensorDict ``[n_kept]`` (each role padded to its longest)."""
    if not attempts_kept:
        return None
    parts = {}
    for role, eps in kept.items():
        lengths = np.array([len(e["observation"]) for e in eps])
        t_max = int(lengths.max())
        parts[role] = {
            "length": torch.as_tensor(lengths),
            **{key: torch.as_tensor(_pad([e[key] for e in eps], t_max if key not in ("action", "success") else t_max - 1))
               for key in ("observation", "achieved_goal", "desired_goal", "action", "success", "phase")},
        }
    return TensorDict({"attempt": torch.as_tensor(attempts_kept), **parts}, batch_size=[len(attempts_kept)])


def _chunk_dir(root: Path, chunk: int) -> Path:
    return root / "chunks" / f"chunk_{chunk:05d}"


def _commit_chunk(root: Path, chunk: int, td: TensorDict | None, counts: dict[str, int]) -> None:
    final = _chunk_dir(root, chunk)
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp_chunk_{chunk:05d}_", dir=root / "chunks"))
    if td is not None:
        td.memmap(prefix=tmp / "data")
        (tmp / "checksums.json").write_text(json.dumps(_file_digests(tmp / "data"), indent=0))
    (tmp / "counts.json").write_text(json.dumps(counts))
    os.replace(tmp, final)


def _file_digests(folder: Path) -> dict[str, str]:
    """SHA-256 of every file under ``folder`` (memmap files carry no checksum of their own)."""
    return {str(f.relative_to(folder)): hashlib.sha256(f.read_bytes()).hexdigest()
            for f in sorted(folder.rglob("*")) if f.is_file()}


def _verify_chunk(chunk_dir: Path) -> None:
    sums_file = chunk_dir / "checksums.json"
    if not sums_file.exists():  # chunks written before checksums existed are loaded unchecked
        return
    try:
        want = json.loads(sums_file.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{sums_file}: corrupt checksum file ({err})") from err
    got = _file_digests(chunk_dir / "data")
    for rel, digest in want.items():
        if got.get(rel) != digest:
            what = "missing" if rel not in got else "checksum mismatch (truncated or corrupted)"
            raise ValueError(f"{chunk_dir / 'data' / rel}: {what}")


def _chunk_worker(args: tuple[TwinConfig, int]) -> tuple[int, TensorDict | None, dict[str, int]]:
    config, chunk = args
    td, counts = _generate_chunk(config, chunk)
    return chunk, (td.to_dict() if td is not None else None), counts


def generate_twins(config: TwinConfig, out_dir: str | Path, *, progress: bool = True) -> TwinDataset:
    """Generate (or resume) a twin dataset in ``out_dir``.

    Args:
        config: What to generate.
        out_dir: Dataset folder; an existing one with the same config is resumed, a different config raises.
        progress: Show a tqdm bar.

    Returns:
        The finished :class:`TwinDataset`.

    Example:
        >>> import tempfile
        >>> from tbc.data import TwinConfig, generate_twins
        >>> cfg = TwinConfig("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0", n_episodes=2, chunk_size=2)
        >>> ds = generate_twins(cfg, tempfile.mkdtemp(), progress=False)
        >>> len(ds)
        2
    """
    root = Path(out_dir)
    (root / "chunks").mkdir(parents=True, exist_ok=True)
    cfg_file = root / "config.json"
    if cfg_file.exists():
        saved = json.loads(cfg_file.read_text())
        # the number of workers does not change the content: any may resume a run; fields added after a
        # dataset was written take their defaults
        defaults = asdict(TwinConfig(config.teacher_id, config.student_id, config.n_episodes))
        mine = json.loads(json.dumps(asdict(config)))
        same = {k: v for k, v in {**defaults, **saved}.items() if k not in _RUNTIME_FIELDS} == {
            k: v for k, v in mine.items() if k not in _RUNTIME_FIELDS
        }
        if not same:
            raise ValueError(f"{root} holds a twin dataset with a different config {saved}; use another folder")
    else:
        atomic_write_text(json.dumps(asdict(config), indent=2), cfg_file)
    for stale in (root / "chunks").glob(".tmp_chunk_*"):
        shutil.rmtree(stale, ignore_errors=True)

    n_chunks_max = -(-config.attempts_limit // config.chunk_size)
    done = {int(p.name.split("_")[1]) for p in (root / "chunks").glob("chunk_*")}

    def kept_so_far() -> int:
        total = 0
        for c in sorted(done):
            if any(c2 not in done for c2 in range(c)):
                break
            total += json.loads((_chunk_dir(root, c) / "counts.json").read_text())["kept"]
        return total

    bar = tqdm(total=config.n_episodes, desc="twin episodes", disable=not progress, initial=min(kept_so_far(), config.n_episodes))
    next_chunk = 0
    if config.backend != "pool":
        try:
            _generate_with_collector(config, root, done, kept_so_far, bar)
        finally:
            bar.close()
        next_chunk = n_chunks_max  # the pool loop below has nothing left to do
    pool = None
    if config.workers > 1 and config.backend == "pool":
        import concurrent.futures as cf

        # unlike multiprocessing.Pool, which replaces a worker that dies at start-up for ever, the executor
        # breaks: a worker that cannot start (or dies mid-chunk) fails the run at once (_pool_map)
        pool = cf.ProcessPoolExecutor(config.workers, mp_context=mp.get_context("spawn"))
    try:
        while kept_so_far() < config.n_episodes and next_chunk < n_chunks_max:
            batch = []
            while len(batch) < config.workers and next_chunk < n_chunks_max:
                if next_chunk not in done:
                    batch.append(next_chunk)
                next_chunk += 1
            if not batch:
                continue
            if pool is None:
                results = [(c, *_generate_chunk(config, c)) for c in batch]
            else:
                results = [(c, TensorDict(td) if td is not None else None, counts)
                           for c, td, counts in _pool_map(pool, [(config, c) for c in batch])]
            for c, td, counts in results:
                if td is not None and len(td.batch_size) == 0:
                    td = TensorDict(td.to_dict(), batch_size=[len(td["attempt"])])
                _commit_chunk(root, c, td, counts)
                done.add(c)
            bar.n = min(kept_so_far(), config.n_episodes)
            bar.refresh()
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
        bar.close()
    if kept_so_far() < config.n_episodes:
        raise RuntimeError(
            f"only {kept_so_far()} of {config.n_episodes} twin episodes succeeded within {config.attempts_limit} attempts; "
            "the teachers fail too often on this pair"
        )
    _write_meta(root, config)
    return TwinDataset.load(root)


def _pool_map(pool: Any, jobs: list) -> list:
    """``_chunk_worker`` over ``jobs`` in the executor; a dead worker raises a ``RuntimeError`` naming the cause."""
    from concurrent.futures.process import BrokenProcessPool

    try:
        return list(pool.map(_chunk_worker, jobs))
    except BrokenProcessPool as err:
        main = getattr(sys.modules.get("__main__"), "__file__", None)
        hint = (" The main script has no file (read from standard input or typed in): spawned workers re-import it "
                "and cannot start. Run it from a file, under `if __name__ == \"__main__\":`, or use workers=1."
                if main is None or not Path(main).exists() else
                " If the main script starts work at import, guard it with `if __name__ == \"__main__\":`; "
                "otherwise a worker was killed (memory?).")
        raise RuntimeError(f"a twin-generation worker process died ({err}); the chunks committed so far are kept "
                           f"and a new call resumes after them.{hint}") from err


def _generate_with_collector(config: TwinConfig, root: Path, done: set[int], kept_so_far: Any, bar: Any) -> None:
    """Generate the missing chunks on TorchRL collectors (see :mod:`tbc.collectors.twin_env`)."""
    from tbc.collectors.twin_env import collect_twin_chunks

    if kept_so_far() >= config.n_episodes:
        return
    start = min(c for c in range(len(done) + 1) if c not in done)  # the first missing chunk
    backend = "ray" if config.backend == "ray" else "single" if config.workers == 1 else "multisync"
    chunks = collect_twin_chunks(config, start, backend=backend, ray_address=config.ray_address)
    try:
        for c, td, counts in chunks:
            if c not in done:  # chunks after the first missing one may exist already (same content)
                _commit_chunk(root, c, td, counts)
                done.add(c)
            bar.n = min(kept_so_far(), config.n_episodes)
            bar.refresh()
            if kept_so_far() >= config.n_episodes:
                break
    finally:
        chunks.close()


def _write_meta(root: Path, config: TwinConfig) -> None:
    import gymnasium as gym

    import tbc.envs  # noqa: F401

    counts = {"attempts": 0, "kept": 0, "rejected_spec": 0, "failed_teacher": 0, "failed_student": 0}
    for p in sorted((root / "chunks").glob("chunk_*")):
        for k, v in json.loads((p / "counts.json").read_text()).items():
            counts[k] += v
    robots = {}
    for role, env_id, kw in (("teacher", config.teacher_id, config.teacher_kwargs),
                             ("student", config.student_id, config.student_kwargs)):
        u = gym.make(env_id, **kw).unwrapped
        robots[role] = {"env_id": env_id, "robot": u.robot.name, "task": u.task.name,
                        "observation_dim": int(u.robot.observation_dim), "action_dim": int(u.robot.action_dim)}
    meta = {
        "format": _FORMAT,
        "tbc_version": __version__,
        "config": asdict(config),
        "robots": robots,
        "counts": counts,
        "rejection_rate": 1.0 - counts["kept"] / max(counts["attempts"], 1),
    }
    atomic_write_text(json.dumps(meta, indent=2), root / "meta.json")


class TwinDataset:
    """A finished twin dataset: ``n`` episodes of a teacher and a student, each with its own length.

    Attributes:
        meta: The metadata (config, robots, counts, rejection rate, tbc version).
        data: A TensorDict ``[n]`` with ``teacher`` and ``student`` sub-dicts (padded trajectories and
            ``length``) and ``attempt`` (the attempt index of each episode).

    Example:
        >>> from tbc.data import TwinDataset
        >>> TwinDataset.load("/no/such/dir")
        Traceback (most recent call last):
        ...
        FileNotFoundError: /no/such/dir: no twin dataset (meta.json missing)
    """

    def __init__(self, root: Path, meta: dict[str, Any], data: TensorDict) -> None:
        self.root, self.meta, self.data = root, meta, data

    @classmethod
    def load(cls, path: str | Path, *, teacher_env: Any = None, student_env: Any = None) -> TwinDataset:
        """Load a dataset; when envs are given, check robot names and observation sizes against them."""
        root = Path(path)
        meta_file = root / "meta.json"
        if not meta_file.exists():
            raise FileNotFoundError(f"{root}: no twin dataset (meta.json missing)")
        try:
            meta = json.loads(meta_file.read_text())
        except json.JSONDecodeError as err:
            raise ValueError(f"{meta_file}: corrupt metadata ({err})") from err
        if meta.get("format") != _FORMAT:
            raise ValueError(f"{meta_file}: format {meta.get('format')!r}, expected {_FORMAT!r}")
        missing = [k for k in ("config", "robots", "counts") if k not in meta]
        if missing:
            raise ValueError(f"{meta_file}: incomplete metadata, missing {missing}")
        for role, env in (("teacher", teacher_env), ("student", student_env)):
            if env is None:
                continue
            u = getattr(env, "unwrapped", env)
            want = meta["robots"][role]
            got = {"robot": u.robot.name, "observation_dim": int(u.robot.observation_dim)}
            if want["robot"] != got["robot"] or want["observation_dim"] != got["observation_dim"]:
                raise ValueError(f"{root}: the dataset's {role} is {want['robot']} (obs {want['observation_dim']}), "
                                 f"the env given is {got['robot']} (obs {got['observation_dim']})")
        n = meta["config"]["n_episodes"]
        parts = []
        for p in sorted((root / "chunks").glob("chunk_*")):
            if (p / "data").exists():
                _verify_chunk(p)
                try:
                    parts.append(TensorDict.load_memmap(p / "data"))
                except Exception as err:  # noqa: BLE001 - report which file is bad
                    raise ValueError(f"{p}: corrupt chunk ({err})") from err
        if not parts:
            raise ValueError(f"{root}: no episodes")
        data = _cat_padded(parts)[:n]
        if data.shape[0] < n:
            raise ValueError(f"{root}: {data.shape[0]} episodes on disk, metadata promises {n}")
        return cls(root, meta, data)

    def __len__(self) -> int:
        return int(self.data.shape[0])

    def features(self, role: str) -> list[np.ndarray]:
        """Per-episode ``observation ⊕ desired_goal`` arrays ``[T_i, obs + 3]`` of ``"teacher"`` or ``"student"``."""
        if role not in ("teacher", "student"):
            raise ValueError(f"role must be 'teacher' or 'student', got {role!r}")
        part = self.data[role]
        obs = part["observation"].numpy()
        goal = part["desired_goal"].numpy()
        lengths = part["length"].numpy()
        return [np.concatenate([obs[i, :t], goal[i, :t]], axis=-1) for i, t in enumerate(lengths)]


def _cat_padded(parts: list[TensorDict]) -> TensorDict:
    """Concatenate chunks whose time axes may differ in length (pad to the longest)."""
    out = {}
    for role in ("teacher", "student"):
        keys = parts[0][role].keys()
        out[role] = {}
        for key in keys:
            tensors = [p[role][key].as_tensor() if hasattr(p[role][key], "as_tensor") else p[role][key] for p in parts]
            tensors = [torch.as_tensor(t) for t in tensors]
            if tensors[0].ndim >= 2:
                t_max = max(t.shape[1] for t in tensors)
                tensors = [torch.nn.functional.pad(t, (0, 0) * (t.ndim - 2) + (0, t_max - t.shape[1])) for t in tensors]
            out[role][key] = torch.cat(tensors)
    attempt = torch.cat([torch.as_tensor(p["attempt"]) for p in parts])
    return TensorDict({"attempt": attempt, **out}, batch_size=[attempt.shape[0]])
