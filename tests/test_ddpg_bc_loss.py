"""Tests of tbc.objectives.ddpg_bc (DDPGBCLoss, BCWeightSchedule), in the style of TorchRL's loss tests."""

from __future__ import annotations

import io
import warnings

import pytest
import torch
from tensordict import TensorDict
from torchrl.objectives import SoftUpdate, ValueEstimators

from tbc.modules import make_ddpg_actor_critic
from tbc.objectives.ddpg_bc import BCWeightSchedule, DDPGBCLoss

torch.set_num_threads(1)

OBS, GOAL, ACT = 5, 3, 2


def _ac(seed: int = 0, hidden=(16, 16)):
    torch.manual_seed(seed)
    return make_ddpg_actor_critic(OBS, GOAL, ACT, hidden=hidden)


def _batch(B: int = 32, seed: int = 1, demo: str | None = "half", reward: float | None = None) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    td = TensorDict(
        {
            "observation": torch.randn(B, OBS, generator=g),
            "desired_goal": torch.randn(B, GOAL, generator=g),
            "action": torch.rand(B, ACT, generator=g) * 2 - 1,
            "next": {
                "observation": torch.randn(B, OBS, generator=g),
                "desired_goal": torch.randn(B, GOAL, generator=g),
                "reward": (
                    -(torch.rand(B, 1, generator=g) < 0.7).float() if reward is None else torch.full((B, 1), reward)
                ),
                "done": torch.zeros(B, 1, dtype=torch.bool),
                "terminated": torch.zeros(B, 1, dtype=torch.bool),
            },
        },
        [B],
    )
    if demo == "half":
        td["is_demo"] = torch.arange(B) % 2 == 0
    elif demo == "none_true":
        td["is_demo"] = torch.zeros(B, dtype=torch.bool)
    return td


def _loss(ac, **kwargs) -> DDPGBCLoss:
    loss = DDPGBCLoss(ac.actor, ac.critic, **kwargs)
    loss._updater = SoftUpdate(loss, eps=0.95)  # silences the "no target updater" warning
    return loss


def _grads(loss: DDPGBCLoss, name: str) -> dict[str, torch.Tensor | None]:
    params = getattr(loss, f"{name}_params")
    return {str(k): v.grad for k, v in params.items(True, True) if v.requires_grad}


def _zero(loss: DDPGBCLoss) -> None:
    for p in loss.parameters():
        p.grad = None


def _is_zero(grads) -> bool:
    return all(g is None or bool((g == 0).all()) for g in grads.values())


def _is_nonzero(grads) -> bool:
    return any(g is not None and bool((g != 0).any()) for g in grads.values())


# -- gradients ----------------------------------------------------------------------------------


@pytest.mark.parametrize("term,moves", [("loss_value", "value_network"), ("loss_actor", "actor_network"),
                                        ("loss_bc", "actor_network")])
def test_each_term_moves_only_its_network(term, moves):
    ac = _ac()
    ac.update_normalizers(_batch(64, seed=5))
    loss = _loss(ac, q_filter=False)
    _zero(loss)
    loss(_batch())[term].backward()
    other = "value_network" if moves == "actor_network" else "actor_network"
    assert _is_nonzero(_grads(loss, moves)), f"{term} gave no gradient to {moves}"
    assert _is_zero(_grads(loss, other)), f"{term} leaked a gradient into {other}"
    for key, value in loss.target_actor_network_params.items(True, True):
        assert value.grad is None and not value.requires_grad, key
    for key, value in loss.target_value_network_params.items(True, True):
        assert value.grad is None and not value.requires_grad, key


def test_loss_params_are_the_modules_params():
    ac = _ac()
    loss = _loss(ac)
    loss_ids = {id(p) for p in loss.parameters()}
    assert {id(p) for p in ac.actor.parameters()} | {id(p) for p in ac.critic.parameters()} == loss_ids


# -- inputs -------------------------------------------------------------------------------------


@pytest.mark.parametrize("demo", ["half", None])
def test_input_not_mutated(demo):
    ac = _ac()
    loss = _loss(ac)
    td = _batch(demo=demo)
    before = td.clone()
    out = loss(td)
    (out["loss_actor"] + out["loss_value"] + out["loss_bc"]).backward()
    assert set(td.keys(True, True)) == set(before.keys(True, True))
    assert (td == before).all()
    for value in td.values(True, True):
        assert value.grad_fn is None


def test_output_keys_and_shapes():
    ac = _ac()
    loss = _loss(ac)
    out = loss(_batch(B=16))
    assert set(out.keys()) == set(loss.out_keys)
    for key in loss.out_keys:
        shape = (16,) if key == "td_error" else ()
        assert out[key].shape == shape, key
    assert float(out["demo_fraction"]) == 0.5


# -- actor loss -----------------------------------------------------------------------------------


def test_actor_loss_formula():
    ac = _ac()
    loss = _loss(ac, actor_coef=0.001, action_l2_coef=1.0)
    td = _batch()
    with torch.no_grad():
        x = td.select("observation", "desired_goal").clone()
        a = ac.actor(x)["action"]
        q = ac.critic(x)["state_action_value"].squeeze(-1)
        expected = 0.001 * (-q.mean() + a.pow(2).mean())
    torch.testing.assert_close(loss(td)["loss_actor"].detach(), expected)


# -- BC and Q-filter ------------------------------------------------------------------------------


def _bc_reference(ac, td):
    with torch.no_grad():
        x = td.select("observation", "desired_goal").clone()
        pi = ac.actor(x)["action"]
        q_pi = ac.critic(x.clone())["state_action_value"].squeeze(-1)
        q_demo = ac.critic(td.select("observation", "desired_goal", "action").clone())["state_action_value"].squeeze(-1)
        err = (pi - td["action"]).pow(2).sum(-1)
    return pi, q_pi, q_demo, err


def test_q_filter_masks_exactly_where_q_demo_not_greater():
    ac = _ac(seed=3)
    ac.update_normalizers(_batch(64, seed=5))
    td = _batch(B=64, seed=7)
    pi, _, _, _ = _bc_reference(ac, td)
    # demo rows whose demo action equals the policy action have Q(s, a_demo) == Q(s, pi(s)): masked
    td["action"][:8] = pi[:8]
    _, q_pi, q_demo, err = _bc_reference(ac, td)
    demo = td["is_demo"]
    expected_mask = demo & (q_demo > q_pi)
    assert 0 < int(expected_mask.sum()) < int(demo.sum())  # the test exercises both outcomes
    assert not expected_mask[:8].any()

    loss = _loss(ac, q_filter=True, reduction="none")
    out = loss(td)
    rows = out["loss_bc"].detach()
    assert torch.equal(rows != 0, expected_mask & (err > 0))
    torch.testing.assert_close(rows, torch.where(expected_mask, err, torch.zeros_like(err)))
    torch.testing.assert_close(out["bc_mask_fraction"], expected_mask.sum() / demo.sum())

    for bc_reduction, denom in (("mean", demo.sum()), ("sum", 1)):
        out = _loss(ac, q_filter=True, bc_coef=0.5, bc_reduction=bc_reduction)(td)
        torch.testing.assert_close(out["loss_bc"].detach(), 0.5 * err[expected_mask].sum() / denom)

    out = _loss(ac, q_filter=False)(td)
    torch.testing.assert_close(out["loss_bc"].detach(), err[demo].sum() / demo.sum())
    assert float(out["bc_mask_fraction"]) == 1.0


def test_direct_loss_actor_call_computes_q_filter_itself():
    ac = _ac(seed=3)
    td = _batch(B=64, seed=7)
    loss = _loss(ac, q_filter=True)
    _, loss_bc_direct, _ = loss.loss_actor(td)
    torch.testing.assert_close(loss_bc_direct, loss(td)["loss_bc"])


@pytest.mark.parametrize("demo", [None, "none_true"])
def test_without_demos_bc_is_zero(demo):
    ac = _ac()
    loss = _loss(ac)
    td = _batch(demo=demo)
    out = loss(td)
    assert float(out["loss_bc"].detach()) == 0.0
    assert float(out["bc_mask_fraction"]) == 0.0 and float(out["demo_fraction"]) == 0.0
    _zero(loss)
    out["loss_bc"].backward()
    assert _is_zero(_grads(loss, "actor_network")) and _is_zero(_grads(loss, "value_network"))


def test_set_keys_is_demo():
    ac = _ac()
    loss = _loss(ac, q_filter=False)
    td = _batch()
    td.rename_key_("is_demo", "from_teacher")
    assert float(loss(td)["loss_bc"].detach()) == 0.0
    loss.set_keys(is_demo="from_teacher")
    assert float(loss(td)["loss_bc"].detach()) > 0.0
    assert "from_teacher" in loss.in_keys
    with pytest.raises(ValueError):
        loss.set_keys(not_a_key="x")


# -- critic target --------------------------------------------------------------------------------


def _set_critic_output_bias(ac, value: float) -> None:
    last = ac.critic.module.mlp[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.fill_(value)


@pytest.mark.parametrize("bias,expected", [(100.0, 0.0), (-1000.0, -50.0)])
def test_target_clipped_to_sparse_range(bias, expected):
    ac = _ac()
    _set_critic_output_bias(ac, bias)
    td = _batch(reward=-1.0)
    out = _loss(ac)(td)  # gamma 0.98: [-50, 0]
    assert torch.allclose(out["target_value"], torch.tensor(expected))
    out = _loss(ac, target_clip=None)(td)
    torch.testing.assert_close(out["target_value"], torch.tensor(-1.0 + 0.98 * bias))
    out = _loss(ac, target_clip=(None, -5.0))(td)
    assert float(out["target_value_max"]) <= -5.0


def test_target_uses_target_actor_and_critic():
    ac = _ac()
    loss = _loss(ac, target_clip=None)
    td = _batch()
    target_actor = make_ddpg_actor_critic(OBS, GOAL, ACT, hidden=(16, 16))
    target_actor.actor.load_state_dict(ac.actor.state_dict())
    target_actor.critic.load_state_dict(ac.critic.state_dict())
    # move the online networks away from the targets
    with torch.no_grad():
        for p in loss.parameters():
            p.add_(torch.randn_like(p) * 0.3)
    nxt = td["next"].select("observation", "desired_goal").clone()
    with torch.no_grad():
        q_next = target_actor.critic(target_actor.actor(nxt))["state_action_value"]
    expected = (td["next", "reward"] + 0.98 * q_next).squeeze(-1)
    torch.testing.assert_close(loss(td)["target_value"], expected.mean())
    # terminated rows do not bootstrap
    td["next", "terminated"][:] = True
    td["next", "done"][:] = True
    torch.testing.assert_close(loss(td)["target_value"], td["next", "reward"].mean())


def test_value_loss_is_mse_to_target():
    ac = _ac()
    loss = _loss(ac, target_clip=None)
    td = _batch()
    out = loss(td)
    with torch.no_grad():
        q = ac.critic(td.select("observation", "desired_goal", "action").clone())["state_action_value"].squeeze(-1)
    expected_target = out["td_error"].sqrt()  # |q - y|
    torch.testing.assert_close(out["loss_value"].detach(), expected_target.pow(2).mean())
    torch.testing.assert_close(out["pred_value"], q.mean())


def test_gamma_and_value_estimator():
    ac = _ac()
    loss = _loss(ac, gamma=0.9)
    assert loss.target_clip == pytest.approx((-10.0, 0.0))
    loss.make_value_estimator(ValueEstimators.TD0, gamma=0.5)
    assert float(loss.value_estimator.gamma) == 0.5
    assert loss.target_clip == pytest.approx((-2.0, 0.0))
    with pytest.raises(NotImplementedError):
        loss.make_value_estimator(ValueEstimators.TD1)
    with pytest.raises(ValueError):
        loss.make_value_estimator(gamma=1.0)


# -- target networks and normaliser ---------------------------------------------------------------


def test_soft_update_moves_targets():
    ac = _ac()
    loss = DDPGBCLoss(ac.actor, ac.critic)
    updater = SoftUpdate(loss, eps=0.95)
    old = {n: getattr(loss, f"target_{n}_params").clone() for n in ("actor_network", "value_network")}
    opt = torch.optim.SGD(loss.parameters(), lr=0.1)
    out = loss(_batch())
    (out["loss_actor"] + out["loss_value"] + out["loss_bc"]).backward()
    opt.step()
    updater.step()
    for name in ("actor_network", "value_network"):
        src = getattr(loss, f"{name}_params")
        tgt = getattr(loss, f"target_{name}_params")
        n_moved = 0
        for key, value in src.items(True, True):
            if value.requires_grad:
                expected = 0.95 * old[name][key] + 0.05 * value.detach()
                torch.testing.assert_close(tgt[key], expected)
                n_moved += int(not torch.equal(tgt[key], old[name][key]))
        assert n_moved > 0


def test_target_networks_see_live_normaliser():
    ac = _ac()
    loss = _loss(ac, target_clip=None)
    td = _batch()
    before = loss(td)["target_value"]
    ac.update_normalizers(_batch(100, seed=9).apply(lambda x: x * 10 + 3 if x.is_floating_point() else x))
    after = loss(td)["target_value"]
    assert not torch.allclose(before, after)
    for name in ("actor_network", "value_network"):
        tgt = getattr(loss, f"target_{name}_params")
        assert tgt["module", "obs_normalizer", "mean"].data_ptr() == ac.obs_normalizer.mean.data_ptr()


def test_dtype_cast_keeps_normaliser_shared():
    ac = _ac()
    loss = _loss(ac)
    loss.half()
    ptr = ac.obs_normalizer.mean.data_ptr()
    assert ac.obs_normalizer.mean.dtype == torch.float16
    for name in ("actor_network_params", "value_network_params", "target_actor_network_params",
                 "target_value_network_params"):
        assert getattr(loss, name)["module", "obs_normalizer", "mean"].data_ptr() == ptr, name
    assert ac.critic.module.goal_normalizer.m2.data_ptr() == loss.actor_network_params[
        "module", "goal_normalizer", "m2"].data_ptr()


def test_no_annotation_warnings_and_state_dict_round_trip():
    ac = _ac()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        loss = DDPGBCLoss(ac.actor, ac.critic, bc_coef=BCWeightSchedule(1.0, kind="linear", num_steps=10))
        SoftUpdate(loss, eps=0.95)
    loss.bc_schedule.step(4)
    ac.update_normalizers(_batch(50))
    loss(_batch())
    buf = io.BytesIO()
    torch.save(loss.state_dict(), buf)
    buf.seek(0)
    ac2 = _ac(seed=11)
    loss2 = _loss(ac2, bc_coef=BCWeightSchedule(1.0, kind="linear", num_steps=10))
    loss2.load_state_dict(torch.load(buf, weights_only=False))
    assert loss2.bc_schedule.step_count == 4
    assert torch.equal(ac2.obs_normalizer.mean, ac.obs_normalizer.mean)
    td = _batch()
    for key in ("loss_actor", "loss_value", "loss_bc"):
        torch.testing.assert_close(loss2(td)[key], loss(td)[key])


# -- schedule -------------------------------------------------------------------------------------


def test_schedule_values():
    const = BCWeightSchedule(0.3)
    assert [const.value for _ in range(3) if const.step()] == [0.3] * 3
    lin = BCWeightSchedule(1.0, 0.2, kind="linear", num_steps=4)
    vals = []
    for _ in range(6):
        vals.append(lin.value)
        lin.step()
    assert vals == pytest.approx([1.0, 0.8, 0.6, 0.4, 0.2, 0.2])
    exp = BCWeightSchedule(1.0, 0.1, kind="exponential", decay=0.5)
    vals = []
    for _ in range(4):
        vals.append(exp.value)
        exp.step()
    assert vals == pytest.approx([1.0, 0.55, 0.325, 0.2125])
    assert BCWeightSchedule(0.0, 1.0, kind="linear", num_steps=2).step().value == pytest.approx(0.5)


def test_loss_uses_schedule():
    ac = _ac()
    loss = _loss(ac, q_filter=False, bc_coef=BCWeightSchedule(1.0, 0.0, kind="linear", num_steps=2))
    td = _batch()
    first = loss(td)["loss_bc"].detach()
    loss.bc_schedule.step()
    half = loss(td)
    torch.testing.assert_close(half["loss_bc"].detach(), first * 0.5)
    assert float(half["bc_weight"]) == 0.5
    loss.bc_schedule.step()
    assert float(loss(td)["loss_bc"].detach()) == 0.0


@pytest.mark.parametrize(
    "kwargs",
    [
        {"initial": -1.0},
        {"initial": 1.0, "kind": "cosine"},
        {"initial": 1.0, "kind": "linear"},
        {"initial": 1.0, "kind": "exponential", "decay": 1.5},
    ],
)
def test_schedule_validation(kwargs):
    with pytest.raises(ValueError):
        BCWeightSchedule(**kwargs)


@pytest.mark.parametrize(
    "kwargs",
    [{"gamma": 1.0}, {"target_clip": (0.0, -1.0)}, {"target_clip": "yes"}, {"actor_coef": -1.0},
     {"bc_reduction": "max"}, {"loss_function": "huber"}, {"bc_coef": -0.1}],
)
def test_loss_validation(kwargs):
    ac = _ac()
    with pytest.raises(ValueError):
        DDPGBCLoss(ac.actor, ac.critic, **kwargs)


# -- anchor to a reference policy ------------------------------------------------------------------


def test_anchor_to_the_reference_policy():
    ac = _ac()
    ac.update_normalizers(_batch(64, seed=5))
    loss = _loss(ac, q_filter=False, anchor_coef=0.5, bc_coef=4.0)
    loss.set_reference()
    batch = _batch()
    assert float(loss(batch)["loss_anchor"].detach()) == 0.0  # the actor is its own reference
    with torch.no_grad():  # move the actor away from the reference
        for value in loss.actor_network_params.values(True, True):
            if value.requires_grad:
                value.add_(0.1 * torch.randn_like(value))
    ref_before = loss.reference_actor_params.clone()
    out = loss(batch)
    policy = loss.actor_network(batch.select("observation", "desired_goal").clone())["action"]
    with loss.reference_actor_params.to_module(loss.actor_network):
        ref = loss.actor_network(batch.select("observation", "desired_goal").clone())["action"]
    expected = 0.5 * 4.0 * (policy - ref).pow(2).sum(-1).mean()
    torch.testing.assert_close(out["loss_anchor"], expected)
    _zero(loss)
    out["loss_anchor"].backward()
    assert _is_nonzero(_grads(loss, "actor_network")) and _is_zero(_grads(loss, "value_network"))
    assert (loss.reference_actor_params == ref_before).all()  # frozen: no gradient, no change
    assert (batch == _batch()).all() and "action" in batch.keys()  # the input is not written
    assert "reference_actor_params" in "".join(loss.state_dict().keys())  # saved with checkpoints
    assert float(_loss(ac)(batch)["loss_anchor"]) == 0.0  # off by default
    with pytest.raises(RuntimeError, match="anchor_coef > 0"):
        _loss(ac).set_reference()
    with pytest.raises(ValueError, match="anchor_coef"):
        _loss(ac, anchor_coef=-1.0)


# -- clipped double Q (two critic heads) ---------------------------------------------------------


def test_two_critic_heads_regress_to_the_smallest_heads_target():
    torch.manual_seed(0)
    ac = make_ddpg_actor_critic(OBS, GOAL, ACT, hidden=(16, 16), num_critics=2)
    loss = _loss(ac, target_clip=None)
    td = _batch()
    with torch.no_grad():
        for p in loss.parameters():  # online networks away from the (identical) targets
            p.add_(torch.randn_like(p) * 0.3)
    out = loss(td)
    # the targets of `loss` are the networks before the perturbation: recompute them from its target params
    with torch.no_grad(), loss.target_actor_network_params.to_module(loss.actor_network), \
            loss.target_value_network_params.to_module(loss.value_network):
        q_next = loss.value_network(loss.actor_network(td["next"].select("observation", "desired_goal").clone()))
    heads = q_next["state_action_value"]
    assert heads.shape == (32, 2) and not torch.allclose(heads[:, 0], heads[:, 1])
    expected = (td["next", "reward"].squeeze(-1) + 0.98 * heads.min(-1).values)
    torch.testing.assert_close(out["target_value"], expected.mean())
    with torch.no_grad():
        q = ac.critic(td.select("observation", "desired_goal", "action").clone())["state_action_value"]
    torch.testing.assert_close(out["loss_value"].detach(), (q - expected.unsqueeze(-1)).pow(2).sum(-1).mean())
    torch.testing.assert_close(out["pred_value"], q[:, 0].mean())
    # n-step rows (the HER buffer's steps_to_next_obs) discount the smaller head by gamma ** m; the input is not changed
    td["steps_to_next_obs"] = torch.full((32, 1), 3)
    before = td.clone()
    expected_n = td["next", "reward"].squeeze(-1) + 0.98 ** 3 * heads.min(-1).values
    torch.testing.assert_close(loss(td)["target_value"], expected_n.mean())
    assert (td == before).all()


def test_two_critic_heads_each_term_moves_only_its_network_and_both_heads_learn():
    torch.manual_seed(0)
    ac = make_ddpg_actor_critic(OBS, GOAL, ACT, hidden=(16, 16), num_critics=2)
    loss = _loss(ac)
    out = loss(_batch())
    out["loss_value"].backward()
    assert _is_zero(_grads(loss, "actor_network"))
    value_grads = _grads(loss, "value_network")
    assert any("extra_heads" in k and g is not None and bool((g != 0).any()) for k, g in value_grads.items())
    assert any("extra_heads" not in k and g is not None and bool((g != 0).any()) for k, g in value_grads.items())
    _zero(loss)
    loss(_batch())["loss_actor"].backward()
    assert _is_zero(_grads(loss, "value_network")) and _is_nonzero(_grads(loss, "actor_network"))


def test_num_critics_is_validated():
    with pytest.raises(ValueError, match="num_heads"):
        make_ddpg_actor_critic(OBS, GOAL, ACT, hidden=(16,), num_critics=0)
