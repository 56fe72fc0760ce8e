"""Experience collection on TorchRL's collectors: one process, local worker processes, or Ray.

:func:`make_collector` builds a TorchRL collector for one of three backends, always through TorchRL's
own classes (nothing here schedules workers itself):

* ``"single"``: :class:`torchrl.collectors.Collector` in this process (the default).
* ``"multisync"``: ``Collector(backend="process", sync=True)``, i.e. a
  :class:`~torchrl.collectors.MultiSyncCollector` with ``num_workers`` local worker processes.
* ``"multiasync"``: ``Collector(backend="process", sync=False)``, i.e. a
  :class:`~torchrl.collectors.MultiAsyncCollector`: each batch comes from one worker, which starts on its
  next batch at once, so collection runs *while the learner updates* (on a second core). The batch
  being collected during an update phase uses the weights of the previous sync (one cycle of policy
  lag), and which weights a worker holds depends on timing: runs are not bit-reproducible.
* ``"ray"``: ``Collector(backend="ray", sync=True)``, i.e. a
  :class:`~torchrl.collectors.distributed.RayCollector` with ``num_workers`` Ray actors, on a local
  Ray instance or on a cluster (``ray_address``). Policy weights reach the actors through TorchRL's
  :class:`~torchrl.weight_update.RayWeightSyncScheme`.

With several workers a batch holds ``frames_per_batch / num_workers`` steps of each worker, one worker
per row (Ray: ``[num_workers, T]``). Give each worker whole episodes (``reset_at_each_iter=True`` and a
per-worker batch that is a multiple of the episode length) and write batches with
:class:`tbc.replay.EpisodeWriter` grouped by row (``traj_key=None``): TorchRL's trajectory ids are
counted per Ray actor, so two workers' ids collide and must not be used to join episode pieces.

:func:`sync_policy_weights` pushes the learner's current weights to the collector (the learner may be
on another device than the workers); :func:`resolve_device` turns a device setting into a
``torch.device`` and refuses CUDA where there is none.

Ray is imported only when the ``"ray"`` backend is used.
"""

from __future__ import annotations

import copy
import sys
from collections.abc import Callable
from typing import Any

__all__ = ["BACKENDS", "EnvFactory", "collection_policy", "make_collector", "resolve_device",
           "sync_policy_weights"]

BACKENDS = ("single", "multisync", "multiasync", "ray")
_ENDLESS = sys.maxsize  # RayCollector stops at once on total_frames=-1: "endless" is a huge budget


class EnvFactory:
    """Picklable env constructor for collector workers: ``tbc.envs.make_env(env_id, **kwargs)``.

    It limits the worker process to one thread first (see :mod:`tbc.threads`), so it can be sent to
    worker processes and Ray actors (it holds only the id and the keyword arguments). With
    ``num_envs > 1`` it builds a :class:`tbc.envs.batched.BatchedGoalEnv` of that many copies instead (one
    TensorDict per step for all of them: cheaper per env step than one ``make_env`` env).

    Args:
        env_id: Registered env id.
        threads: Threads of the worker process (``None``: leave as is). Defaults to 1.
        num_envs: Copies of the env stepped side by side in the worker. Defaults to 1.
        **make_kwargs: Passed to :func:`tbc.envs.make_env` (or to :class:`~tbc.envs.batched.BatchedGoalEnv`).

    Example:
        >>> import pickle
        >>> from tbc.collectors import EnvFactory
        >>> factory = pickle.loads(pickle.dumps(EnvFactory("tbc/FetchPush-v0")))
        >>> factory().observation_spec["observation"].shape
        torch.Size([25])
        >>> EnvFactory("tbc/FetchPush-v0", num_envs=2)().batch_size
        torch.Size([2])
    """

    def __init__(self, env_id: str, *, threads: int | None = 1, num_envs: int = 1, **make_kwargs: Any) -> None:
        if not isinstance(env_id, str):
            raise TypeError(f"env_id must be a str, got {type(env_id).__name__}")
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive int, got {num_envs!r}")
        self.env_id, self.threads, self.num_envs, self.make_kwargs = env_id, threads, num_envs, dict(make_kwargs)

    def __call__(self):
        if self.threads is not None:
            from tbc.threads import limit_threads

            limit_threads(self.threads)
        if self.num_envs > 1:
            from tbc.envs.batched import BatchedGoalEnv

            return BatchedGoalEnv(self.env_id, self.num_envs, **self.make_kwargs)
        from tbc.envs import make_env

        return make_env(self.env_id, **self.make_kwargs)

    def __repr__(self) -> str:
        return (f"EnvFactory({self.env_id!r}, threads={self.threads!r}, num_envs={self.num_envs!r}, "
                f"**{self.make_kwargs!r})")


def resolve_device(device: Any) -> Any:
    """Turn a device setting into a ``torch.device``.

    Args:
        device: ``"auto"`` (CUDA when available, else CPU), ``"cpu"``, ``"cuda"``, ``"cuda:N"``, or a
            ``torch.device``.

    Returns:
        The ``torch.device``.

    Raises:
        ValueError: For an unknown device string, or a CUDA device where CUDA is not available (or the
            index is out of range).

    Example:
        >>> import torch
        >>> from tbc.collectors import resolve_device
        >>> resolve_device("cpu")
        device(type='cpu')
        >>> resolve_device("auto") == torch.device("cuda" if torch.cuda.is_available() else "cpu")
        True
        >>> resolve_device("tpu")
        Traceback (most recent call last):
        ...
        ValueError: device must be 'auto', 'cpu', 'cuda' or 'cuda:N', got 'tpu'
    """
    import torch

    if isinstance(device, torch.device):
        dev = device
    elif isinstance(device, str):
        if device == "auto":
            return torch.device("cuda" if torch.cuda.is_available() else "cpu")
        try:
            dev = torch.device(device)
        except RuntimeError:
            dev = None
        if dev is None or dev.type not in ("cpu", "cuda"):
            raise ValueError(f"device must be 'auto', 'cpu', 'cuda' or 'cuda:N', got {device!r}")
    else:
        raise ValueError(f"device must be 'auto', 'cpu', 'cuda' or 'cuda:N', got {device!r}")
    if dev.type == "cuda":
        if not torch.cuda.is_available():
            raise ValueError(f"device {str(dev)!r} was asked for but CUDA is not available on this machine "
                             "(torch.cuda.is_available() is False); use device='cpu' or 'auto'")
        if dev.index is not None and dev.index >= torch.cuda.device_count():
            raise ValueError(f"device {str(dev)!r}: only {torch.cuda.device_count()} CUDA device(s) here")
    elif dev.type != "cpu":
        raise ValueError(f"device must be 'auto', 'cpu', 'cuda' or 'cuda:N', got {device!r}")
    return dev


def _check_backend(backend: str, num_workers: int) -> None:
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if isinstance(num_workers, bool) or not isinstance(num_workers, int) or num_workers < 1:
        raise ValueError(f"num_workers must be a positive int, got {num_workers!r}")
    if backend == "single" and num_workers != 1:
        raise ValueError(f"backend 'single' runs one worker, got num_workers={num_workers}; "
                         "use backend='multisync' or 'ray' for more")


def collection_policy(policy: Any, learner_device: Any) -> Any:
    """The policy a collector should get: ``policy`` itself on CPU, else a CPU copy of it.

    Collection runs on CPU workers. A learner on CUDA keeps its networks there and hands the collector
    a CPU copy, kept up to date by :func:`sync_policy_weights`. On CPU the collector shares the
    learner's modules (no copy, no sync needed for ``"single"``).

    Example:
        >>> import torch
        >>> from tbc.collectors import collection_policy
        >>> net = torch.nn.Linear(2, 2)
        >>> collection_policy(net, torch.device("cpu")) is net
        True
    """
    import torch

    if torch.device(learner_device).type == "cpu":
        return policy
    return copy.deepcopy(policy).to("cpu")


def sync_policy_weights(collector: Any, policy: Any, collect_policy: Any | None = None) -> bool:
    """Send ``policy``'s current weights (parameters and buffers, e.g. normalisers) to the collector.

    Uses the collector's own :meth:`~torchrl.collectors.BaseCollector.update_policy_weights_` (TorchRL's
    weight-sync schemes: shared memory for local workers, :class:`~torchrl.weight_update.RayWeightSyncScheme`
    for Ray). Nothing is sent when the collector runs in this process on the very modules of ``policy``.

    Args:
        collector: A collector from :func:`make_collector`.
        policy: The learner's policy module (any device).
        collect_policy: The module the collector was built with (``None``: ``policy``).

    Returns:
        Whether weights were sent.

    Example:
        >>> import torch
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl.envs import GymEnv
        >>> from tbc.collectors import make_collector, sync_policy_weights
        >>> learner = TensorDictModule(torch.nn.Linear(3, 1), ["observation"], ["action"])
        >>> actor = TensorDictModule(torch.nn.Linear(3, 1), ["observation"], ["action"])  # e.g. a CPU copy
        >>> c = make_collector(lambda: GymEnv("Pendulum-v1"), actor, frames_per_batch=10)
        >>> sync_policy_weights(c, learner, actor), torch.equal(actor.module.weight, learner.module.weight)
        (True, True)
        >>> sync_policy_weights(c, actor)  # the collector's own modules, in this process: nothing to send
        False
        >>> c.shutdown()
    """
    from tensordict import TensorDict
    from torchrl.collectors import Collector

    collect_policy = policy if collect_policy is None else collect_policy
    if type(collector) is Collector and collect_policy is policy:
        return False
    weights = TensorDict.from_module(policy).data.to("cpu")
    if type(collector) is Collector:  # in-process copy: copy the new weights into it
        TensorDict.from_module(collect_policy).data.update_(weights)
    else:
        collector.update_policy_weights_(weights)
    return True


def make_collector(
    create_env_fn: Callable[[], Any],
    policy: Any,
    *,
    frames_per_batch: int,
    total_frames: int = -1,
    backend: str = "single",
    num_workers: int = 1,
    ray_address: str | None = None,
    ray_init_config: dict[str, Any] | None = None,
    remote_config: dict[str, Any] | None = None,
    **collector_kwargs: Any,
) -> Any:
    """Build a TorchRL collector running ``policy`` (on CPU) in ``create_env_fn``'s envs.

    Args:
        create_env_fn: Env constructor, or one per worker; picklable for ``"multisync"`` and ``"ray"``
            (e.g. an :class:`EnvFactory`).
        policy: A TensorDict module on CPU (see :func:`collection_policy`); ``None`` for random actions.
        frames_per_batch: Steps per batch, over all workers (a multiple of ``num_workers``); with
            ``"multiasync"`` every batch holds this many steps of a single worker.
        total_frames: Steps before the collector stops; ``-1`` for endless.
        backend: ``"single"``, ``"multisync"``, ``"multiasync"`` or ``"ray"``.
        num_workers: Worker processes / Ray actors (1 for ``"single"``).
        ray_address: Ray cluster to join (``"auto"``, ``"ray://head:10001"``...); ``None`` starts a
            local Ray instance unless this process already called ``ray.init``. ``"ray"`` only.
        ray_init_config: Extra ``ray.init`` keyword arguments for the instance started here.
        remote_config: Ray resources of each actor. Defaults to ``{"num_cpus": 1, "num_gpus": 0}``
            (collection on CPU workers, whatever GPUs the cluster has).
        **collector_kwargs: Passed on to each worker's :class:`~torchrl.collectors.Collector`
            (``reset_at_each_iter``, ``exploration_type``, ...).

    Returns:
        A TorchRL collector (:class:`~torchrl.collectors.BaseCollector`); call ``shutdown()`` at the end.

    Raises:
        ValueError: For an unknown backend, a bad ``num_workers``, a ``frames_per_batch`` that does
            not split evenly over the workers, or Ray options with another backend.
        ImportError: For ``"ray"`` when Ray is not installed.

    Example:
        >>> import torch
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl.envs import GymEnv
        >>> from tbc.collectors import make_collector
        >>> policy = TensorDictModule(torch.nn.Linear(3, 1), ["observation"], ["action"])
        >>> collector = make_collector(lambda: GymEnv("Pendulum-v1"), policy, frames_per_batch=20,
        ...                            total_frames=40)
        >>> [batch.numel() for batch in collector]
        [20, 20]
        >>> collector.shutdown()
        >>> make_collector(lambda: None, policy, frames_per_batch=20, backend="dask")
        Traceback (most recent call last):
        ...
        ValueError: backend must be one of ('single', 'multisync', 'multiasync', 'ray'), got 'dask'
    """
    from torchrl.collectors import Collector

    _check_backend(backend, num_workers)
    if isinstance(frames_per_batch, bool) or not isinstance(frames_per_batch, int) or frames_per_batch < 1:
        raise ValueError(f"frames_per_batch must be a positive int, got {frames_per_batch!r}")
    if frames_per_batch % num_workers:
        raise ValueError(f"frames_per_batch ({frames_per_batch}) must be a multiple of num_workers ({num_workers})")
    if backend != "ray" and (ray_address is not None or ray_init_config or remote_config):
        raise ValueError(f"ray_address, ray_init_config and remote_config are for backend='ray', not {backend!r}")
    if backend == "single":
        return Collector(create_env_fn, policy, frames_per_batch=frames_per_batch, total_frames=total_frames,
                         **collector_kwargs)
    if backend in ("multisync", "multiasync"):
        from torchrl.weight_update import SharedMemWeightSyncScheme

        # atomic: workers act with the weights of the last sync_policy_weights(), never a half-updated mix
        if policy is not None:
            collector_kwargs.setdefault("weight_sync_schemes", {"policy": SharedMemWeightSyncScheme(atomic=True)})
        sync = backend == "multisync"
        return Collector(create_env_fn, policy, backend="process", num_collectors=num_workers, sync=sync,
                         frames_per_batch=frames_per_batch, total_frames=total_frames, **collector_kwargs)
    try:
        import ray  # noqa: F401
    except ImportError as err:  # pragma: no cover - ray is a dependency
        raise ImportError("backend='ray' needs Ray: pip install 'ray>=2.40'") from err
    init = {"include_dashboard": False, "log_to_driver": False, **(ray_init_config or {})}
    if ray_address is not None:
        init["address"] = ray_address
    remote = {"num_cpus": 1, "num_gpus": 0, **(remote_config or {})}
    import inspect

    from torchrl.collectors.distributed import RayCollector

    # RayCollector overwrites some per-worker settings with its own arguments: pass those at its level
    own = set(inspect.signature(RayCollector.__init__).parameters)
    top = {k: v for k, v in collector_kwargs.items() if k in own}
    inner = {k: v for k, v in collector_kwargs.items() if k not in own}
    collector = Collector(
        create_env_fn, policy, backend="ray", num_collectors=num_workers, sync=True,
        frames_per_batch=frames_per_batch, total_frames=_ENDLESS if total_frames < 0 else total_frames,
        backend_options={"ray_init_config": init, "remote_configs": remote, "collector_kwargs": inner, **top},
    )
    if policy is not None:  # connects TorchRL's RayWeightSyncScheme before the first batch
        collector.update_policy_weights_(policy)
    return collector
