"""DDPG loss with a behaviour-cloning term on demonstrations (HER-DDPG + BC, Nair et al. 2018).

:class:`DDPGBCLoss` is a TorchRL :class:`~torchrl.objectives.LossModule` in the idiom of
:class:`~torchrl.objectives.DDPGLoss`, with the pieces HER-DDPG and Translated Behaviour Cloning need:

* target actor *and* target critic (``convert_to_functional(..., create_target_params=True)``),
  updated by :class:`torchrl.objectives.SoftUpdate` (HER uses ``eps=0.95`` after every 40 updates);
* TD(0) target ``y = r + gamma * (1 - terminated) * Q'(s', pi'(s'))`` with ``gamma = 0.98`` and ``y``
  clipped to ``[-1 / (1 - gamma), 0]`` (sparse ``{-1, 0}`` rewards; configurable or off);
* a critic with several heads (``state_action_value`` of shape ``[*batch, k]``, e.g.
  ``make_ddpg_actor_critic(num_critics=2)``) gets TD3's clipped double Q: every head regresses to the
  smallest head's target, and the actor and the Q-filter use head 0 (Fujimoto et al. 2018; no target
  policy smoothing);
* actor loss ``actor_coef * mean(-Q(s, pi(s)) + action_l2_coef * mean_i pi(s)_i^2)``;
* BC loss ``w_t * sum_demo ||pi(s) - a_demo||^2`` over demonstration rows (a boolean ``"is_demo"``
  entry), optionally Q-filtered (only rows with ``Q(s, a_demo) > Q(s, pi(s))`` are cloned), with a
  weight ``w_t`` from a :class:`BCWeightSchedule` (constant, linear or exponential annealing).

Without an ``"is_demo"`` entry (or with all of it ``False``) the loss is plain HER-DDPG and
``loss_bc`` is 0. The total loss is ``loss_actor + loss_value + loss_bc + loss_anchor`` (``loss_anchor``
is 0 unless ``anchor_coef > 0``); ``loss_value`` moves only the critic, the other three only the actor, so
one backward over the sum is right.

The 2019 TBC runs used ``actor_coef=0.001``, ``action_l2_coef=1.0``, ``bc_coef=0.0078`` with
``bc_reduction="sum"`` and the Q-filter on (batches of 128 agent + 128 demo rows).

Note:
    TorchRL clones *buffers* into the target parameters too, and ``SoftUpdate`` only updates
    entries that require grad, so a normaliser inside the networks would be frozen at its
    construction-time statistics in the target networks. This loss makes the target networks use
    the live buffers of the online networks (the running normaliser statistics are not a
    target-network quantity: HER baselines share them too).
"""

from __future__ import annotations

from copy import deepcopy
from dataclasses import dataclass
from typing import Any, Literal

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule, dispatch
from tensordict.utils import NestedKey, unravel_key
from torchrl.modules.tensordict_module.actors import ActorCriticWrapper
from torchrl.objectives.common import LossModule
from torchrl.objectives.utils import (
    ValueEstimators,
    _cache_values,
    dispatch_value_estimator,
    distance_loss,
)

from tbc.objectives.bc_schedule import BCWeightSchedule

__all__ = ["DDPGBCLoss"]

def _squeeze_to(mask: torch.Tensor, shape: torch.Size) -> torch.Tensor:
    while mask.ndim > len(shape) and mask.shape[-1] == 1:
        mask = mask.squeeze(-1)
    return mask.expand(shape)


class DDPGBCLoss(LossModule):
    """DDPG (+ HER) loss with an optional, Q-filtered behaviour-cloning term.

    Args:
        actor_network: Deterministic policy, e.g. ``make_ddpg_actor_critic(...).actor``; writes the
            ``action`` key.
        value_network: Q network reading the actor's inputs and the action, writing
            ``"state_action_value"`` (``[*batch, 1]``, or ``[*batch, k]`` for ``k`` heads: clipped double Q).

    Keyword Args:
        gamma: Discount of the TD(0) target. Defaults to 0.98. ``make_value_estimator(gamma=...)``
            changes it too.
        loss_function: Critic regression loss, ``"l2"``, ``"l1"`` or ``"smooth_l1"``. Defaults to
            ``"l2"`` (HER baselines: mean squared error).
        target_clip: ``"auto"`` clips the TD target to ``[-1 / (1 - gamma), 0]`` (sparse rewards
            in ``{-1, 0}``); a ``(low, high)`` pair (either may be ``None``) clips to it; ``None``
            disables clipping. Defaults to ``"auto"``.
        actor_coef: Weight ``lambda_1`` of the DDPG actor loss. Defaults to 1.
        action_l2_coef: Weight of the mean squared action penalty inside the actor loss. Defaults
            to 1 (HER baselines).
        bc_coef: Weight ``lambda_2`` of the BC loss: a float (constant) or a
            :class:`BCWeightSchedule` (call ``loss.bc_schedule.step()`` once per update). Defaults
            to 1.
        q_filter: Clone a demo row only where ``Q(s, a_demo) > Q(s, pi(s))``. Defaults to ``True``.
        bc_reduction: ``"mean"`` divides the summed squared BC error of the cloned rows by the
            number of demo rows in the batch; ``"sum"`` does not (2019 code). Defaults to
            ``"mean"``.
        anchor_coef: Weight, relative to the BC weight of the moment, of an anchor term
            ``|pi(s) - pi_ref(s)|^2`` on every row of the batch (``loss_anchor``), ``pi_ref`` being a frozen
            copy of the actor taken by :meth:`set_reference` (e.g. after BC pre-training): behaviour cloning
            of the reference policy on the agent's own states, annealed with the BC weight. Defaults to 0
            (off; no reference is kept).
        delay_actor: Use a target actor. Defaults to ``True`` (HER-DDPG).
        delay_value: Use a target critic. Defaults to ``True``.
        reduction: ``"mean"``, ``"sum"`` or ``"none"`` (per-row losses). Defaults to ``"mean"``.

    Raises:
        ValueError: On an invalid coefficient, ``gamma``, ``target_clip`` or reduction.

    Output keys: ``loss_actor``, ``loss_value``, ``loss_bc``, ``loss_anchor``, ``pred_value``, ``target_value``,
    ``pred_value_max``, ``target_value_max``, ``td_error`` (per row), ``bc_mask_fraction``
    (fraction of the demo rows that were cloned), ``demo_fraction``, ``bc_weight``.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.objectives import SoftUpdate
        >>> from tbc.modules import make_ddpg_actor_critic
        >>> from tbc.objectives.ddpg_bc import DDPGBCLoss
        >>> _ = torch.manual_seed(0)
        >>> ac = make_ddpg_actor_critic(obs_dim=5, goal_dim=3, action_dim=2, hidden=(32, 32))
        >>> loss = DDPGBCLoss(ac.actor, ac.critic, actor_coef=1.0, bc_coef=1.0)
        >>> updater = SoftUpdate(loss, eps=0.95)
        >>> B = 8
        >>> batch = TensorDict({
        ...     "observation": torch.randn(B, 5), "desired_goal": torch.randn(B, 3),
        ...     "action": torch.rand(B, 2) * 2 - 1, "is_demo": torch.arange(B) % 2 == 0,
        ...     "next": {"observation": torch.randn(B, 5), "desired_goal": torch.randn(B, 3),
        ...              "reward": -torch.ones(B, 1), "done": torch.zeros(B, 1, dtype=torch.bool),
        ...              "terminated": torch.zeros(B, 1, dtype=torch.bool)},
        ... }, [B])
        >>> out = loss(batch)
        >>> (out["loss_actor"] + out["loss_value"] + out["loss_bc"]).backward()
        >>> updater.step()
        >>> float(out["demo_fraction"]), float(out["target_value_max"]) <= 0.0
        (0.5, True)
    """

    @dataclass
    class _AcceptedKeys:
        """Maintains default values for all configurable tensordict keys.

        Attributes:
            state_action_value: Key of the critic output. Defaults to ``"state_action_value"``.
            priority: Key of the squared TD error in the output. Defaults to ``"td_error"``.
            reward: Reward key (read under ``"next"``). Defaults to ``"reward"``.
            done: Done key (read under ``"next"``). Defaults to ``"done"``.
            terminated: Terminated key (read under ``"next"``). Defaults to ``"terminated"``.
            action: Action key (the taken / demonstrated action). Defaults to ``"action"``.
            is_demo: Boolean key marking demonstration rows. Defaults to ``"is_demo"``.
        """

        state_action_value: NestedKey = "state_action_value"
        priority: NestedKey = "td_error"
        reward: NestedKey = "reward"
        done: NestedKey = "done"
        terminated: NestedKey = "terminated"
        action: NestedKey = "action"
        is_demo: NestedKey = "is_demo"

    tensor_keys: _AcceptedKeys
    default_keys = _AcceptedKeys
    default_value_estimator: ValueEstimators = ValueEstimators.TD0
    SUPPORTED_VALUE_ESTIMATORS = (ValueEstimators.TD0,)
    out_keys = [
        "loss_actor",
        "loss_value",
        "loss_bc",
        "loss_anchor",
        "pred_value",
        "target_value",
        "pred_value_max",
        "target_value_max",
        "td_error",
        "bc_mask_fraction",
        "demo_fraction",
        "bc_weight",
    ]

    actor_network: TensorDictModule
    value_network: TensorDictModule
    actor_network_params: TensorDictParams
    value_network_params: TensorDictParams
    target_actor_network_params: TensorDictParams
    target_value_network_params: TensorDictParams

    def __init__(
        self,
        actor_network: TensorDictModule,
        value_network: TensorDictModule,
        *,
        gamma: float = 0.98,
        loss_function: str = "l2",
        target_clip: tuple[float | None, float | None] | Literal["auto"] | None = "auto",
        actor_coef: float = 1.0,
        action_l2_coef: float = 1.0,
        bc_coef: float | BCWeightSchedule = 1.0,
        q_filter: bool = True,
        bc_reduction: Literal["mean", "sum"] = "mean",
        anchor_coef: float = 0.0,
        delay_actor: bool = True,
        delay_value: bool = True,
        reduction: Literal["mean", "sum", "none"] = "mean",
    ) -> None:
        self._in_keys = None
        super().__init__()
        self._check_gamma(gamma)
        for name, value in (("actor_coef", actor_coef), ("action_l2_coef", action_l2_coef),
                            ("anchor_coef", anchor_coef)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
                raise ValueError(f"{name} must be a float >= 0, got {value!r}")
        if loss_function not in ("l2", "l1", "smooth_l1"):
            raise ValueError(f"loss_function must be 'l2', 'l1' or 'smooth_l1', got {loss_function!r}")
        if bc_reduction not in ("mean", "sum"):
            raise ValueError(f"bc_reduction must be 'mean' or 'sum', got {bc_reduction!r}")
        if reduction not in ("mean", "sum", "none"):
            raise ValueError(f"reduction must be 'mean', 'sum' or 'none', got {reduction!r}")
        if not isinstance(bc_coef, BCWeightSchedule):
            bc_coef = BCWeightSchedule(bc_coef)  # validates the float
        self._target_clip = self._check_target_clip(target_clip)
        self.gamma = float(gamma)
        self.loss_function = loss_function
        self.actor_coef = float(actor_coef)
        self.action_l2_coef = float(action_l2_coef)
        self.bc_schedule = bc_coef
        self.q_filter = bool(q_filter)
        self.bc_reduction = bc_reduction
        self.reduction = reduction
        self.delay_actor = bool(delay_actor)
        self.delay_value = bool(delay_value)

        actor_critic = ActorCriticWrapper(actor_network, value_network)
        params = TensorDict.from_module(actor_critic)
        params_meta = params.apply(self._make_meta_params, device=torch.device("meta"), filter_empty=False)
        with params_meta.to_module(actor_critic, preserve_module_state=False):
            self.__dict__["actor_critic"] = deepcopy(actor_critic)
        self.convert_to_functional(actor_network, "actor_network", create_target_params=self.delay_actor)
        self.convert_to_functional(value_network, "value_network", create_target_params=self.delay_value)
        self.actor_critic.module[0] = self.actor_network
        self.actor_critic.module[1] = self.value_network
        self.__dict__["_buffer_links"] = self._collect_buffer_links()
        self._relink_buffers()

        self.anchor_coef = float(anchor_coef)
        if self.anchor_coef > 0:  # a frozen copy of the actor's weights and normaliser statistics (buffers)
            self.reference_actor_params = TensorDictParams(
                self.actor_network_params.data.clone(), no_convert=True)
        self.actor_in_keys = list(actor_network.in_keys)
        self.value_exclusive_keys = set(self.value_network.in_keys) - (
            set(self.actor_in_keys) | set(self.actor_network.out_keys)
        )

    # -- validation ----------------------------------------------------------

    @staticmethod
    def _check_gamma(gamma: Any) -> None:
        if isinstance(gamma, bool) or not isinstance(gamma, (int, float)) or not 0 <= gamma < 1:
            raise ValueError(f"gamma must be a float in [0, 1), got {gamma!r}")

    @staticmethod
    def _check_target_clip(target_clip: Any) -> tuple[float | None, float | None] | str | None:
        if target_clip is None or (isinstance(target_clip, str) and target_clip == "auto"):
            return target_clip
        if not isinstance(target_clip, (tuple, list)) or len(target_clip) != 2:
            raise ValueError(f"target_clip must be 'auto', None or a (low, high) pair, got {target_clip!r}")
        low, high = (None if v is None else float(v) for v in target_clip)
        if low is not None and high is not None and not low < high:
            raise ValueError(f"target_clip needs low < high, got {target_clip!r}")
        return (low, high)

    # -- shared buffers --------------------------------------------------------

    def _collect_buffer_links(self) -> list[list[tuple[Any, ...]]]:
        """Group every place that must hold the same buffer (or frozen parameter) tensor.

        A group holds the online entries (actor params, value params: the normalisers are shared by
        actor and critic), the target entries, and the buffers of the user's modules themselves.
        """
        groups: dict[tuple[int, torch.dtype, tuple[int, ...]], list[tuple[Any, ...]]] = {}

        def _add(tensor: torch.Tensor, location: tuple[Any, ...]) -> None:
            ident = (tensor.data_ptr(), tensor.dtype, tuple(tensor.shape))
            groups.setdefault(ident, []).append(location)

        for name in ("actor_network", "value_network"):
            params = getattr(self, f"{name}_params")
            for key, value in params.items(True, True):
                if not value.requires_grad:
                    _add(value, ("params", f"{name}_params", key))
                    if f"target_{name}_params" in self._modules:
                        _add(value, ("params", f"target_{name}_params", key))
            module = getattr(self, name)
            for bname, buf in module.named_buffers(remove_duplicate=False):
                if buf is not None:
                    path, _, leaf = bname.rpartition(".")
                    _add(buf, ("module", module, path, leaf))
        return [locs for locs in groups.values() if any(loc[0] == "params" for loc in locs)]

    def _relink_buffers(self) -> None:
        """Make every location of a group hold the tensor of the group's first params entry.

        TorchRL clones buffers into target params (and ``SoftUpdate`` never updates them), and a
        ``.to(...)`` of the loss casts each entry separately; both would give the target networks,
        the critic or the user's modules stale copies of the running normaliser statistics.
        """
        for locations in self.__dict__.get("_buffer_links", []):
            first = next(loc for loc in locations if loc[0] == "params")
            canonical = self._modules[first[1]].get(first[2])
            for loc in locations:
                if loc[0] == "params":
                    self._modules[loc[1]].set(loc[2], canonical)
                else:
                    _, module, path, leaf = loc
                    owner = module.get_submodule(path) if path else module
                    owner._buffers[leaf] = canonical

    def _apply(self, fn, *args, **kwargs):
        out = super()._apply(fn, *args, **kwargs)
        self._relink_buffers()
        return out

    # -- keys ----------------------------------------------------------------

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        if self._value_estimator is not None:
            self._value_estimator.set_keys(
                value=self._tensor_keys.state_action_value,
                reward=self._tensor_keys.reward,
                done=self._tensor_keys.done,
                terminated=self._tensor_keys.terminated,
            )
        self._set_in_keys()

    def _set_in_keys(self) -> None:
        keys = {
            unravel_key(("next", self.tensor_keys.reward)),
            unravel_key(("next", self.tensor_keys.done)),
            unravel_key(("next", self.tensor_keys.terminated)),
            unravel_key(self.tensor_keys.is_demo),
            *self.actor_in_keys,
            *[unravel_key(("next", key)) for key in self.actor_in_keys],
            *self.value_network.in_keys,
        }
        self._in_keys = sorted(keys, key=str)

    @property
    def in_keys(self) -> list[NestedKey]:
        if self._in_keys is None:
            self._set_in_keys()
        return self._in_keys

    @in_keys.setter
    def in_keys(self, values: list[NestedKey]) -> None:
        self._in_keys = values

    # -- value estimator -----------------------------------------------------

    def make_value_estimator(self, value_type: ValueEstimators | None = None, **hyperparams) -> DDPGBCLoss:
        """Build the TD(0) target estimator (the only one supported: HER relabels single steps).

        Example:
            >>> from tbc.modules import make_ddpg_actor_critic
            >>> from tbc.objectives.ddpg_bc import DDPGBCLoss
            >>> ac = make_ddpg_actor_critic(3, 2, 1, hidden=(8,))
            >>> loss = DDPGBCLoss(ac.actor, ac.critic).make_value_estimator(gamma=0.9)
            >>> round(float(loss.value_estimator.gamma), 6), [round(c, 6) for c in loss.target_clip]
            (0.9, [-10.0, 0.0])
        """
        if "gamma" in hyperparams:
            self._check_gamma(hyperparams["gamma"])
            self.gamma = float(hyperparams["gamma"])
        value_type, hp = self._prepare_value_estimator_kwargs(value_type, **hyperparams)
        if value_type is None:
            self._sync_gamma()
            return self
        dispatch_value_estimator(
            self,
            value_type,
            supported=self.SUPPORTED_VALUE_ESTIMATORS,
            tensor_keys={
                "value": self.tensor_keys.state_action_value,
                "reward": self.tensor_keys.reward,
                "done": self.tensor_keys.done,
                "terminated": self.tensor_keys.terminated,
            },
            value_network=self.actor_critic,
            **hp,
        )
        return self

    def _sync_gamma(self) -> None:
        # keep self.gamma (a Python float, used by the "auto" target clip) in line with an estimator
        # given as an instance
        est_gamma = getattr(self._value_estimator, "gamma", None)
        if est_gamma is not None and abs(float(est_gamma) - self.gamma) > 1e-6:
            self.gamma = float(est_gamma)

    @property
    def target_clip(self) -> tuple[float | None, float | None] | None:
        """The ``(low, high)`` clip of the TD target in use (``None``: no clipping)."""
        if isinstance(self._target_clip, str):
            return (-1.0 / (1.0 - self.gamma), 0.0)
        return self._target_clip

    @property
    @_cache_values
    def _cached_target_params(self) -> TensorDict:
        return TensorDict(
            {"module": {"0": self.target_actor_network_params, "1": self.target_value_network_params}},
            batch_size=self.target_actor_network_params.batch_size,
            device=self.target_actor_network_params.device,
        )

    @property
    @_cache_values
    def _cached_detached_value_params(self) -> TensorDictBase:
        return self.value_network_params.detach()

    # -- losses --------------------------------------------------------------

    @staticmethod
    def _heads(value: torch.Tensor, batch_shape: torch.Size) -> torch.Tensor:
        """The critic's output as ``[*batch, heads]`` (a critic may write ``[*batch]``)."""
        return value.unsqueeze(-1) if value.ndim == len(batch_shape) else value

    def loss_value(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Critic loss ``d(Q(s, a), clip(y))``; returns ``(loss, metadata)``.

        ``metadata["pred_value_rows"]`` holds the detached per-row ``Q(s, a)`` (used by the Q-filter).
        """
        td_copy = tensordict.select(*self.value_network.in_keys, strict=False).detach()
        with self.value_network_params.to_module(self.value_network, preserve_module_state=False):
            td_copy = self.value_network(td_copy)
        pred_heads = self._heads(td_copy.get(self.tensor_keys.state_action_value), tensordict.shape)
        pred_val = pred_heads[..., 0]
        with torch.no_grad():
            est_td, heads = tensordict, pred_heads.shape[-1]
            if heads > 1:  # TorchRL's TD(0) wants reward and done shaped like the value: one column per head
                est_td = tensordict.copy()  # a new structure on the same tensors (n-step keys kept)
                keys = [("next", k) for k in (self.tensor_keys.reward, self.tensor_keys.done, self.tensor_keys.terminated)]
                steps = getattr(self.value_estimator.tensor_keys, "steps_to_next_obs", None)  # n-step rows
                keys += [steps] if steps is not None and steps in est_td.keys(True) else []
                for key in keys:
                    est_td.set(key, self._heads(est_td.get(key), tensordict.shape).expand(*tensordict.shape, heads))
            target_heads = self.value_estimator.value_estimate(est_td, target_params=self._cached_target_params)
            # clipped double Q: the smallest head's target (one head: its own)
            target_value = self._heads(target_heads, tensordict.shape).min(-1).values
            clip = self.target_clip
            if clip is not None:
                target_value = target_value.clamp(min=clip[0], max=clip[1])
        loss_value = distance_loss(pred_heads, target_value.unsqueeze(-1).expand_as(pred_heads),
                                   loss_function=self.loss_function).sum(-1)
        with torch.no_grad():
            td_error = (pred_val - target_value).pow(2)
            metadata = {
                "td_error": td_error,
                "pred_value_rows": pred_val.detach(),
                "pred_value": pred_val.mean(),
                "target_value": target_value.mean(),
                "pred_value_max": pred_val.max(),
                "target_value_max": target_value.max(),
            }
        return self._reduce_loss(loss_value, tensordict=tensordict), metadata

    def set_reference(self) -> None:
        """Freeze a copy of the actor as it is now (weights and normaliser statistics) as the anchor's
        ``pi_ref``.

        Raises:
            RuntimeError: If the loss was built with ``anchor_coef=0``.
        """
        if self.anchor_coef <= 0:
            raise RuntimeError("set_reference() needs a loss built with anchor_coef > 0")
        self.reference_actor_params.data.update_(self.actor_network_params.data)

    def loss_actor(
        self, tensordict: TensorDictBase, pred_value: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """Actor and BC losses; returns ``(loss_actor, loss_bc, metadata)``.

        Args:
            tensordict: The batch.
            pred_value: Detached per-row ``Q(s, a)`` of the online critic, for the Q-filter;
                computed here when ``None`` (and needed).
        """
        batch_shape = tensordict.shape
        td_copy = tensordict.select(*self.actor_in_keys, *self.value_exclusive_keys, strict=False).detach()
        with self.actor_network_params.to_module(self.actor_network, preserve_module_state=False):
            td_copy = self.actor_network(td_copy)
        policy_action = td_copy.get(self.tensor_keys.action)
        with self._cached_detached_value_params.to_module(self.value_network, preserve_module_state=False):
            td_copy = self.value_network(td_copy)
        q_pi = self._heads(td_copy.get(self.tensor_keys.state_action_value), batch_shape)[..., 0]
        actor_rows = -q_pi + self.action_l2_coef * policy_action.pow(2).mean(-1)
        loss_actor = self.actor_coef * self._reduce_loss(actor_rows, tensordict=tensordict)

        is_demo = tensordict.get(self.tensor_keys.is_demo, default=None)
        if is_demo is None:
            demo = torch.zeros(batch_shape, dtype=torch.bool, device=q_pi.device)
        else:
            demo = _squeeze_to(is_demo.to(torch.bool), batch_shape)
        mask = demo
        if self.q_filter and is_demo is not None:
            if pred_value is None:
                with torch.no_grad(), self._cached_detached_value_params.to_module(
                    self.value_network, preserve_module_state=False
                ):
                    td_q = self.value_network(
                        tensordict.select(*self.value_network.in_keys, strict=False).detach()
                    )
                pred_value = self._heads(td_q.get(self.tensor_keys.state_action_value), batch_shape)[..., 0]
            mask = demo & (pred_value.detach() > q_pi.detach())
        demo_action = tensordict.get(self.tensor_keys.action).detach()
        bc_rows = torch.where(mask, (policy_action - demo_action).pow(2).sum(-1), torch.zeros_like(q_pi))
        weight = self.bc_schedule.value
        n_demo = demo.sum()
        if self.reduction == "none":
            loss_bc = weight * bc_rows
        elif self.bc_reduction == "sum":
            loss_bc = weight * bc_rows.sum()
        else:
            loss_bc = weight * bc_rows.sum() / n_demo.clamp_min(1)
        if self.anchor_coef > 0:
            with torch.no_grad(), self.reference_actor_params.to_module(self.actor_network, preserve_module_state=False):
                ref_action = self.actor_network(  # select() makes a new TensorDict: the input is not written
                    tensordict.select(*self.actor_in_keys, strict=False).detach()
                ).get(self.tensor_keys.action)
            anchor_rows = self.anchor_coef * weight * (policy_action - ref_action).pow(2).sum(-1)
            loss_anchor = anchor_rows if self.reduction == "none" else self._reduce_loss(anchor_rows, tensordict=tensordict)
        else:
            loss_anchor = torch.zeros_like(q_pi) if self.reduction == "none" else q_pi.new_zeros(())
        with torch.no_grad():
            metadata = {
                "bc_mask_fraction": (mask.sum() / n_demo.clamp_min(1)).to(q_pi.dtype),
                "demo_fraction": (n_demo / max(demo.numel(), 1)).to(q_pi.dtype),
                "bc_weight": torch.as_tensor(weight, dtype=q_pi.dtype),
            }
        metadata["loss_anchor"] = loss_anchor  # a loss term (with its graph), returned beside the diagnostics
        return loss_actor, loss_bc, metadata

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        """Compute ``loss_actor``, ``loss_value``, ``loss_bc`` and diagnostics (input not modified).

        Args:
            tensordict: A batch with the actor/critic inputs, ``action``, ``("next", reward / done /
                terminated)``, the next actor inputs and optionally ``is_demo``.

        Returns:
            A TensorDict with batch size ``[]``.
        """
        loss_value, metadata = self.loss_value(tensordict)
        pred_rows = metadata.pop("pred_value_rows")
        loss_actor, loss_bc, metadata_actor = self.loss_actor(tensordict, pred_value=pred_rows)
        metadata.update(metadata_actor)
        return TensorDict(
            {"loss_actor": loss_actor, "loss_value": loss_value, "loss_bc": loss_bc, **metadata},
            batch_size=[],
        )
