"""Tests of tbc.modules.actor_critic (goal-conditioned networks, exploration module)."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from tbc.modules import GaussianEpsilonRandomModule, make_ddpg_actor_critic

torch.set_num_threads(1)


def _td(B=64, obs=6, goal=3, seed=0):
    g = torch.Generator().manual_seed(seed)
    return TensorDict({"observation": torch.randn(B, obs, generator=g) * 10,
                       "desired_goal": torch.randn(B, goal, generator=g)}, [B])


def test_default_architecture_and_keys():
    ac = make_ddpg_actor_critic(6, 3, 4)
    linears = [m for m in ac.actor.module.mlp if isinstance(m, torch.nn.Linear)]
    assert [(lin.in_features, lin.out_features) for lin in linears] == [(9, 256), (256, 256), (256, 256), (256, 4)]
    clin = [m for m in ac.critic.module.mlp if isinstance(m, torch.nn.Linear)]
    assert clin[0].in_features == 13 and clin[-1].out_features == 1
    assert ac.actor.in_keys == ["observation", "desired_goal"] and ac.actor.out_keys == ["action"]
    assert ac.critic.in_keys == ["observation", "desired_goal", "action"]
    assert ac.critic.out_keys == ["state_action_value"]


def test_actor_bounded_and_normalisers_shared():
    torch.manual_seed(0)
    ac = make_ddpg_actor_critic(6, 3, 4, hidden=(32,))
    td = _td()
    assert ac.actor.module.obs_normalizer is ac.critic.module.obs_normalizer is ac.obs_normalizer
    assert ac.actor.module.goal_normalizer is ac.critic.module.goal_normalizer is ac.goal_normalizer
    a = ac.actor(td.clone())["action"]
    assert a.abs().max() <= 1
    ac.update_normalizers(td)
    assert float(ac.obs_normalizer.count) == 64 and float(ac.goal_normalizer.count) == 64
    assert not torch.equal(ac.actor(td.clone())["action"], a)  # the normaliser is used inside


def test_goal_enters_inside_the_module():
    torch.manual_seed(0)
    ac = make_ddpg_actor_critic(6, 3, 2, hidden=(32,))
    td = _td()
    td2 = td.clone()
    td2["desired_goal"] = td2["desired_goal"] + 1.0
    assert not torch.allclose(ac.actor(td.clone())["action"], ac.actor(td2)["action"])


def test_exploration_statistics_and_deterministic_passthrough():
    torch.manual_seed(0)
    n = 20000
    base = torch.zeros(n, 2)

    def run(module, action):
        return module(TensorDict({"action": action.clone()}, [n]))["action"]

    gauss = run(GaussianEpsilonRandomModule(sigma=0.2, random_eps=0.0), base)
    assert abs(gauss.std().item() - 0.2) < 0.005 and abs(gauss.mean().item()) < 0.005
    clipped = run(GaussianEpsilonRandomModule(sigma=0.2, random_eps=0.0), torch.full((n, 2), 0.95))
    assert clipped.max() <= 1.0 and (clipped == 1.0).float().mean() > 0.3
    rand = run(GaussianEpsilonRandomModule(sigma=0.0, random_eps=0.3), base)
    replaced = (rand != 0).any(-1).float().mean().item()
    assert abs(replaced - 0.3) < 0.015
    uniform = rand[(rand != 0).any(-1)]
    assert uniform.min() >= -1 and uniform.max() <= 1 and abs(uniform.std().item() - (1 / 3) ** 0.5) < 0.02
    explore = GaussianEpsilonRandomModule(sigma=0.2, random_eps=0.3)
    assert run(explore, base).abs().max() <= 1
    for mode in (ExplorationType.DETERMINISTIC, ExplorationType.MODE, ExplorationType.MEAN):
        with set_exploration_type(mode):
            assert torch.equal(run(explore, base), base)


def test_random_eps_can_change_and_travels_with_the_weights():
    """The share of random actions is a buffer: settable, validated, and copied by a weight sync."""
    from tensordict import TensorDict as TD

    explore = GaussianEpsilonRandomModule(sigma=0.0, random_eps=0.3)
    explore.random_eps = 0.0
    base = torch.zeros(5000, 2)
    assert torch.equal(explore(TD({"action": base.clone()}, [5000]))["action"], base)
    explore.random_eps = 1.0
    assert (explore(TD({"action": base.clone()}, [5000]))["action"] != 0).all(-1).float().mean() > 0.99
    for bad in (-0.1, 1.5, True, "0.2"):
        with pytest.raises(ValueError, match="random_eps must be in"):
            explore.random_eps = bad
    assert explore.random_eps == 1.0
    learner = make_ddpg_actor_critic(10, 3, 4, hidden=(8,), random_eps=0.3)
    copy = make_ddpg_actor_critic(10, 3, 4, hidden=(8,), random_eps=0.3)
    learner.exploration_policy.module[-1].random_eps = 0.05
    TD.from_module(copy.exploration_policy).data.update_(TD.from_module(learner.exploration_policy).data)  # a sync
    assert copy.exploration_policy.module[-1].random_eps == pytest.approx(0.05)


def test_random_repeat_holds_each_random_action_within_an_episode():
    """``repeat=3``: random actions come in runs of 3 steps of one env, a new episode (step_count 0) ends a run."""
    torch.manual_seed(0)
    explore = GaussianEpsilonRandomModule(sigma=0.0, random_eps=0.2, repeat=3)
    n, steps = 400, 30
    taken = []
    for t in range(steps):
        td = TensorDict({"action": torch.zeros(n, 2), "step_count": torch.full((n, 1), t % 10)}, [n])
        taken.append(explore(td)["action"])
    taken = torch.stack(taken, 1)  # [env, step, action]
    rand = (taken != 0).any(-1)
    share = rand.float().mean().item()
    assert abs(share - 0.2 * 3 / (1 + 0.2 * 2)) < 0.03  # the share of random steps the docstring states
    for env in range(40):
        t = 0
        while t < steps:
            if rand[env, t]:
                run = 1
                while t + run < steps and run < 3 and (t + run) % 10 and torch.equal(taken[env, t + run], taken[env, t]):
                    run += 1
                assert run == 3 or (t + run) % 10 == 0 or t + run == steps  # cut only by an episode's end
                t += run
            else:
                t += 1
    with pytest.raises(ValueError, match="repeat must be an int >= 1"):
        GaussianEpsilonRandomModule(repeat=0)
    one = GaussianEpsilonRandomModule(sigma=0.0, random_eps=0.3)  # repeat=1 draws as before: same stream
    torch.manual_seed(1)
    a = one(TensorDict({"action": torch.zeros(n, 2)}, [n]))["action"]
    torch.manual_seed(1)
    base = torch.zeros(n, 2)
    torch.randn_like(base)  # the Gaussian draw (sigma 0)
    uniform = torch.empty_like(base).uniform_(-1, 1)
    pick = torch.rand(n, 1) < 0.3
    assert torch.equal(a, torch.where(pick, uniform, base))


def test_exploration_policy_runs():
    ac = make_ddpg_actor_critic(6, 3, 2, hidden=(8,))
    with set_exploration_type(ExplorationType.RANDOM):
        a = ac.exploration_policy(_td())["action"]
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        b = ac.exploration_policy(_td())["action"]
    assert a.abs().max() <= 1 and torch.equal(b, ac.actor(_td())["action"])


@pytest.mark.parametrize("kwargs", [{"obs_dim": 0}, {"hidden": (0,)}, {"hidden": 64}, {"random_eps": 2.0}])
def test_builder_validation(kwargs):
    args = {"obs_dim": 3, "goal_dim": 2, "action_dim": 1, **kwargs}
    with pytest.raises(ValueError):
        make_ddpg_actor_critic(**args)


def test_critic_layer_norm_sits_between_each_hidden_layer_and_its_activation():
    ac = make_ddpg_actor_critic(6, 3, 2, hidden=(16, 8), critic_layer_norm=True)
    kinds = [type(m).__name__ for m in ac.critic.module.mlp]
    assert kinds == ["Linear", "LayerNorm", "ReLU", "Linear", "LayerNorm", "ReLU", "Linear"]
    assert [m.normalized_shape for m in ac.critic.module.mlp if isinstance(m, torch.nn.LayerNorm)] == [(16,), (8,)]
    assert not any(isinstance(m, torch.nn.LayerNorm) for m in ac.actor.module.mlp)  # the actor is unchanged
    plain = make_ddpg_actor_critic(6, 3, 2, hidden=(16, 8))
    assert not any(isinstance(m, torch.nn.LayerNorm) for m in plain.critic.module.mlp)
    td = ac.critic(ac.actor(_td()))
    assert td["state_action_value"].shape == (64, 1) and torch.isfinite(td["state_action_value"]).all()
    with pytest.raises(TypeError, match="layer_norm must be a bool"):
        make_ddpg_actor_critic(6, 3, 2, hidden=(8,), critic_layer_norm="yes")
