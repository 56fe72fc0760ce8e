"""DDPG trainer: config validation, a tiny run, exact resume after SIGKILL."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
import torch

import tbc.envs  # noqa: F401  (registers the ids)
from tbc.training import DDPGConfig, train_ddpg

TINY = {"env_id": "tbc/FetchPush-v0", "total_frames": 500, "episodes_per_cycle": 1, "updates_per_cycle": 4,
        "batch_size": 32, "hidden": [32, 32], "eval_every": 200, "eval_episodes": 2, "checkpoint_every": 200}


def test_config_validation():
    with pytest.raises(ValueError, match=r"unknown DDPGConfig fields \['batchsize'\]"):
        DDPGConfig.from_dict({"env_id": "tbc/FetchPush-v0", "batchsize": 3})
    with pytest.raises(ValueError, match="batch_size .* must not exceed buffer_size"):
        DDPGConfig("tbc/FetchPush-v0", batch_size=512, buffer_size=100)
    with pytest.raises(TypeError, match="total_frames must be an int"):
        DDPGConfig("tbc/FetchPush-v0", total_frames=1.5)
    with pytest.raises(ValueError, match="gamma"):
        DDPGConfig("tbc/FetchPush-v0", gamma=1.0)
    with pytest.raises(ValueError, match="bc_schedule"):
        DDPGConfig("tbc/FetchPush-v0", bc_schedule="cosine")
    with pytest.raises(ValueError, match="n_steps must be >= 1"):
        DDPGConfig("tbc/FetchPush-v0", n_steps=0)
    with pytest.raises(ValueError, match="replay_priority"):
        DDPGConfig("tbc/FetchPush-v0", replay_priority="td_error")
    with pytest.raises(ValueError, match="motion_clip"):
        DDPGConfig("tbc/FetchPush-v0", motion_clip=0.0)
    with pytest.raises(ValueError, match="demo_her_ratio must be None or in"):
        DDPGConfig("tbc/FetchPush-v0", demo_her_ratio=1.5)
    with pytest.raises(ValueError, match="demo_her_ratio"):
        DDPGConfig("tbc/FetchPush-v0", demo_her_ratio=True)
    with pytest.raises(TypeError, match="critic_layer_norm must be a bool"):
        DDPGConfig("tbc/FetchPush-v0", critic_layer_norm=1)
    with pytest.raises(ValueError, match="motion_axis_weights .* needs replay_priority='goal_motion'"):
        DDPGConfig("tbc/FetchPush-v0", motion_axis_weights=[1, 1, 3])
    with pytest.raises(ValueError, match="DDPGConfig.motion_axis_weights: axis_weights must be finite"):
        DDPGConfig("tbc/FetchPush-v0", replay_priority="goal_motion", motion_axis_weights=[1, -1, 3])
    with pytest.raises(ValueError, match="motion_floor must be None or a finite number > 0"):
        DDPGConfig("tbc/FetchPush-v0", replay_priority="goal_motion", motion_floor=0.0)
    with pytest.raises(ValueError, match="motion_floor .* needs replay_priority='goal_motion'"):
        DDPGConfig("tbc/FetchPush-v0", motion_floor=0.01)


def test_tiny_run_writes_outputs(tmp_path):
    res = train_ddpg(TINY, tmp_path, progress=False)
    assert res.frames == 500
    assert [x for x, _ in res.curve] == [0, 200, 400]
    assert (tmp_path / "curve.png").stat().st_size > 1000
    saved = json.loads((tmp_path / "curve.json").read_text())
    assert saved["finished"] and saved["curve"] == res.curve
    with pytest.raises(ValueError, match="different config"):
        train_ddpg({**TINY, "seed": 1}, tmp_path, progress=False)


def test_critic_layer_norm_trains_and_is_saved(tmp_path):
    res = train_ddpg({**TINY, "total_frames": 200, "critic_layer_norm": True}, tmp_path, progress=False)
    assert res.frames == 200
    state = torch.load(tmp_path / "checkpoint.pt", weights_only=False)
    norms = {k: v for k, v in state["loss"].items() if k.startswith("value_network_params") and k.endswith("mlp.1.weight")}
    assert norms and all(v.shape == (32,) for v in norms.values())  # LayerNorm(32) after the first layer
    assert any(not torch.equal(v, torch.ones(32)) for v in norms.values())  # and it was trained
    assert json.loads((tmp_path / "config.json").read_text())["critic_layer_norm"] is True


def test_two_critics_train_resume_and_are_saved(tmp_path):
    cfg = {**TINY, "total_frames": 200, "num_critics": 2}
    res = train_ddpg(cfg, tmp_path, progress=False)
    assert res.frames == 200
    state = torch.load(tmp_path / "checkpoint.pt", weights_only=False)
    second = [k for k in state["loss"] if k.startswith("value_network_params") and "extra_heads" in k]
    assert second  # the second Q network is in the checkpoint
    assert json.loads((tmp_path / "config.json").read_text())["num_critics"] == 2
    longer = train_ddpg({**cfg, "total_frames": 400}, tmp_path, progress=False, extend=True)  # from the checkpoint
    assert longer.frames == 400 and longer.curve[: len(res.curve)] == res.curve


def test_motion_axis_weights_run_and_round_trip(tmp_path):
    cfg = {**TINY, "total_frames": 100, "eval_every": 100, "checkpoint_every": 0,
           "replay_priority": "goal_motion", "motion_axis_weights": [1, 1, 3], "motion_floor": 0.01}
    res = train_ddpg(cfg, tmp_path, progress=False)
    assert res.frames == 100
    saved = json.loads((tmp_path / "config.json").read_text())
    assert saved["motion_axis_weights"] == [1.0, 1.0, 3.0]
    assert DDPGConfig.from_dict(saved).motion_axis_weights == (1.0, 1.0, 3.0)
    assert saved["motion_floor"] == 0.01
    with pytest.raises(ValueError, match="motion_axis_weights has 2 entries, tbc/FetchPush-v0's goal 3"):
        train_ddpg({**cfg, "motion_axis_weights": [1, 3]}, tmp_path / "bad", progress=False)


def _weights(path):
    state = torch.load(path / "checkpoint.pt", weights_only=False)
    return state["loss"], state["curve"]


def test_multiasync_collector_trains(tmp_path):
    cfg = {**TINY, "collector": "multiasync", "checkpoint_every": 0}
    res = train_ddpg(cfg, tmp_path, progress=False)
    assert res.frames == 500 and [x for x, _ in res.curve] == [0, 200, 400]
    assert res.extra["collector"] == "multiasync"
    assert res.timings["update"] > 0


@pytest.mark.parametrize(("fused", "priority", "delay"), [(False, "uniform", 1), (True, "uniform", 1),
                                                         (False, "goal_motion", 1), (True, "uniform", 2)],
                         ids=["adam", "fused_adam", "goal_motion_replay", "policy_delay"])
def test_resume_after_sigkill_is_exact(tmp_path, fused, priority, delay):
    cfg = {**TINY, "fused_adam": fused, "replay_priority": priority, "policy_delay": delay}
    train_ddpg(cfg, tmp_path / "ref", progress=False)
    killed = tmp_path / "killed"
    code = f"from tbc.training import train_ddpg; train_ddpg({cfg!r}, {str(killed)!r}, progress=False)"
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 180
    while time.time() < deadline and not (killed / "checkpoint.pt").exists():
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert (killed / "checkpoint.pt").exists()
    frames_at_kill = torch.load(killed / "checkpoint.pt", weights_only=False)["frames"]
    assert frames_at_kill < TINY["total_frames"]
    train_ddpg(cfg, killed, progress=False)
    assert torch.load(killed / "checkpoint.pt", weights_only=False)["optim_actor"]["param_groups"][0]["fused"] is (
        True if fused else None)
    ref, ref_curve = _weights(tmp_path / "ref")
    got, got_curve = _weights(killed)
    assert got_curve == ref_curve
    assert _same(ref, got)


def _same(a, b) -> bool:
    if isinstance(a, torch.Tensor):
        return torch.equal(a, b)
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return a == b


def _scripted_demo():
    """One scripted FetchPush episode as a DemoSet (stands in for a translated demo)."""
    import gymnasium as gym

    from tbc.pipeline import DemoSet
    from tbc.pipeline.transfer import _to_transitions
    from tbc.teachers import make_teacher

    env = gym.make("tbc/FetchPush-v0")
    teacher = make_teacher(env)
    obs, _ = env.reset(seed=0)
    rows, done, first = [], False, True
    while not done:
        action = teacher.act(obs, first=first).astype("float32")
        nxt, r, term, trunc, _ = env.step(action)
        done, first = term or trunc, False
        rows.append((obs, action, r, nxt, term, done))
        obs = nxt
    return DemoSet(_to_transitions(rows), 1, 1, len(rows))


def test_demo_her_ratio_sets_the_demo_buffers_relabelling(tmp_path, monkeypatch):
    import tbc.training
    from tbc.pipeline.tbc_training import train_tbc

    demos = _scripted_demo()
    goal = demos.transitions["desired_goal"][0]
    buffers = {}
    monkeypatch.setattr(tbc.training, "train_ddpg", lambda cfg, out, demo_buffer=None, **kw: demo_buffer)
    for ratio in (None, 0.0):
        cfg = DDPGConfig.from_dict({**TINY, "demo_batch_size": 64, "demo_her_ratio": ratio})
        buffers[ratio] = train_tbc(cfg, demos, tmp_path / str(ratio), progress=False)
    torch.manual_seed(0)
    kept = buffers[0.0].sample()["desired_goal"].eq(goal).all(-1)
    relabelled = buffers[None].sample()["desired_goal"].eq(goal).all(-1)
    assert kept.all()  # demo_her_ratio=0: every demo row keeps the goal it was demonstrated for
    assert (~relabelled).sum() > 0.5 * relabelled.numel()  # None: the agent's her_ratio (0.8) relabels them


def test_reward_threshold_is_the_training_reward_only(tmp_path, monkeypatch):
    import tbc.training
    from tbc.pipeline.tbc_training import train_tbc

    with pytest.raises(ValueError, match="reward_threshold must be None or a radius > 0"):
        DDPGConfig("tbc/FetchPush-v0", reward_threshold=0.0)
    with pytest.raises(ValueError, match="reward_threshold must be None or a radius > 0"):
        DDPGConfig("tbc/FetchPush-v0", reward_threshold=True)
    with pytest.raises(ValueError, match="both set the success radius"):
        DDPGConfig("tbc/FetchPush-v0", reward_threshold=0.03, make_kwargs={"distance_threshold": 0.04})
    assert DDPGConfig("tbc/FetchPush-v0").train_make_kwargs == {}

    # the demos' stored rewards (recorded at 0.05) follow the training radius; the DemoSet is not modified
    demos = _scripted_demo()
    stored = demos.transitions["next", "reward"].clone()
    d = (demos.transitions["next", "achieved_goal"] - demos.transitions["desired_goal"]).norm(dim=-1)
    monkeypatch.setattr(tbc.training, "train_ddpg", lambda cfg, out, demo_buffer=None, **kw: demo_buffer)
    cfg = DDPGConfig.from_dict({**TINY, "demo_batch_size": 64, "demo_her_ratio": 0.0, "reward_threshold": 0.02})
    rb = train_tbc(cfg, demos, tmp_path / "tbc", progress=False)
    assert torch.equal(demos.transitions["next", "reward"], stored)
    assert rb._storage[: len(rb)]["next", "reward"].squeeze(-1).tolist() == ((d < 0.02).float() - 1).tolist()
    assert torch.equal(stored.squeeze(-1), (d < 0.05).float() - 1)
    assert (d < 0.05).sum() > (d < 0.02).sum()  # the scripted push ends within 5 cm but passes through 2-5 cm

    # a run (a wide radius, so that the two disagree on some rows): the agent's stored rewards are at the
    # training radius, the evaluation at the env's 0.05
    monkeypatch.undo()
    import tbc.training.ddpg as ddpg

    seen = {}
    build, evaluate = ddpg._build, ddpg.evaluate_policy

    def spy_build(cfg, env, device=None):
        out = build(cfg, env, device)
        seen["buffer"] = out[1]
        return out

    def spy_evaluate(actor, env_id, *, env=None, **kw):
        seen["eval_threshold"] = env.unwrapped.distance_threshold
        return evaluate(actor, env_id, env=env, **kw)

    monkeypatch.setattr(ddpg, "_build", spy_build)
    monkeypatch.setattr(ddpg, "evaluate_policy", spy_evaluate)
    res = train_ddpg({**TINY, "total_frames": 200, "reward_threshold": 0.3}, tmp_path / "run", progress=False)
    assert res.frames == 200 and seen["eval_threshold"] == 0.05
    rows = seen["buffer"]._storage[: len(seen["buffer"])]
    d = (rows["next", "achieved_goal"] - rows["desired_goal"]).norm(dim=-1)
    assert torch.equal(rows["next", "reward"].squeeze(-1), (d < 0.3).float() - 1)
    assert ((d >= 0.05) & (d < 0.3)).any()  # rows where the two radii disagree
    batch = seen["buffer"].sample()  # relabelled rows too: the HER reward is the training one
    d = (batch["next", "achieved_goal"] - batch["desired_goal"]).norm(dim=-1)
    assert torch.equal(batch["next", "reward"].squeeze(-1), (d < 0.3).float() - 1)
    assert ((d >= 0.05) & (d < 0.3)).any()


def test_bc_pretraining_clones_the_demos(tmp_path):
    from tbc.pipeline import make_demo_buffer

    demos = _scripted_demo()
    td = demos.transitions.select("observation", "desired_goal").clone()
    untrained = demos.transitions["action"].pow(2).sum(-1).mean().item()  # error of a zero action
    err = {}
    for mode in ("bc", "ddpg_bc"):
        cfg = {**TINY, "total_frames": 50, "checkpoint_every": 0, "demo_batch_size": 16, "pretrain_updates": 300,
               "pretrain_actor": mode, "eval_every": 1000, "eval_episodes": 1, "actor_lr": 3e-3}
        res = train_ddpg(cfg, tmp_path / mode, demo_buffer=make_demo_buffer(demos, batch_size=16), progress=False)
        with torch.no_grad():
            err[mode] = (res.actor(td)["action"] - demos.transitions["action"]).pow(2).sum(-1).mean().item()
    # plain cloning fits the one demonstrated episode (one online cycle of 4 updates came after it); the
    # online loss, whose DDPG term follows an untrained critic, fits it worse
    assert err["bc"] < 0.25 * untrained, (err, untrained)
    assert err["bc"] < err["ddpg_bc"], err
    with pytest.raises(ValueError, match="pretrain_actor"):
        DDPGConfig.from_dict({**cfg, "pretrain_actor": "bcq"})


def test_tbc_levers_demos_pretrain(tmp_path):
    from tbc.pipeline import make_demo_buffer

    demos = _scripted_demo()
    cfg = {**TINY, "total_frames": 200, "checkpoint_every": 0, "demo_batch_size": 8, "pretrain_updates": 3,
           "bc_schedule": "linear", "bc_final": 0.0, "bc_steps": 8, "n_steps": 3}
    res = train_ddpg(cfg, tmp_path, demo_buffer=make_demo_buffer(demos, batch_size=8), demo_frames=demos.student_steps,
                     progress=False)
    assert res.frames == 200
    assert res.timings["collect"] > 0
    assert res.curve[0][0] == demos.student_steps  # the x axis starts after the demo budget


def _flat(state, prefix=""):
    if isinstance(state, dict):
        return {k2: v2 for k, v in state.items() for k2, v2 in _flat(v, f"{prefix}/{k}").items()}
    return {prefix: state}


def test_frozen_actor_and_normalizers(tmp_path):
    """``actor_frozen_frames``: only the critic learns; ``normalizer_frozen_frames``: statistics stay put."""
    cfg = {**TINY, "total_frames": 200, "checkpoint_every": 0, "eval_every": 1000, "eval_episodes": 1}
    runs = {}
    for name, extra in (("free", {}), ("frozen", {"actor_frozen_frames": 10_000, "normalizer_frozen_frames": 10_000}),
                        ("thawed", {"actor_frozen_frames": 100, "normalizer_frozen_frames": 100})):
        train_ddpg({**cfg, **extra}, tmp_path / name, progress=False)
        runs[name] = _flat(torch.load(tmp_path / name / "checkpoint.pt", weights_only=False)["loss"])
    init = _flat(_build_loss_state(cfg))
    actor = [k for k in init if k.startswith("/actor_network_params") and ".mlp." in k]
    critic = [k for k in init if k.startswith("/value_network_params") and ".mlp." in k]
    counts = [k for k in init if k.endswith("normalizer.count")]
    assert actor and critic and counts
    assert all(torch.equal(runs["frozen"][k], init[k]) for k in actor)  # the actor kept its weights
    assert not all(torch.equal(runs["frozen"][k], init[k]) for k in critic)  # the critic learnt
    assert all(float(runs["frozen"][k]) == float(init[k]) for k in counts)  # no statistics collected
    for name in ("free", "thawed"):  # after the frozen frames both learn again
        assert not all(torch.equal(runs[name][k], init[k]) for k in actor)
        assert all(float(runs[name][k]) > float(init[k]) for k in counts)
    assert float(runs["thawed"][counts[0]]) < float(runs["free"][counts[0]])  # one cycle's data fewer
    with pytest.raises(ValueError, match="actor_frozen_frames must be >= 0"):
        DDPGConfig.from_dict({**cfg, "actor_frozen_frames": -1})


def test_n_steps_frames_switches_to_one_step_returns(tmp_path, monkeypatch):
    """``n_steps=3, n_steps_frames=100``: 3-step samples in the cycles before 100 env steps, one-step after."""
    import tbc.training.ddpg as ddpg

    seen, real = [], ddpg._update
    monkeypatch.setattr(ddpg, "_update", lambda loss, oa, oc, sample, **kw: (
        seen.append("steps_to_next_obs" in sample.keys()), real(loss, oa, oc, sample, **kw))[1])
    cfg = {**TINY, "total_frames": 200, "checkpoint_every": 0, "eval_every": 1000, "eval_episodes": 1,
           "n_steps": 3, "n_steps_frames": 100}
    train_ddpg(cfg, tmp_path, progress=False)
    assert seen == [True] * 8 + [False] * 8  # 4 cycles of 50 steps, 4 updates each
    with pytest.raises(ValueError, match="n_steps_frames .* needs n_steps > 1"):
        DDPGConfig.from_dict({**cfg, "n_steps": 1})


@pytest.mark.parametrize("collector", ["single", "multisync"])
def test_random_eps_schedule_reaches_the_collector(tmp_path, monkeypatch, collector):
    """``random_eps`` 1 -> 0 over 100 steps: random actions in cycle 0, about half in cycle 1, none after.

    The actor and the normalisers stay frozen for the whole run, so the final actor is the one that
    collected every batch and the share of actions it did not take is the share of random actions. With
    ``"multisync"`` the batches come from a worker process: the schedule's value must travel with the weights.
    """
    import tbc.replay

    batches, real = [], tbc.replay.EpisodeWriter.extend
    monkeypatch.setattr(tbc.replay.EpisodeWriter, "extend",
                        lambda self, data, *a, **kw: (batches.append(data.clone()), real(self, data, *a, **kw))[1])
    cfg = {**TINY, "total_frames": 250, "checkpoint_every": 0, "eval_every": 1000, "eval_episodes": 1,
           "collector": collector, "noise_sigma": 0.0, "random_eps": 1.0, "random_eps_final": 0.0,
           "random_eps_frames": 100, "actor_frozen_frames": 1000, "normalizer_frozen_frames": 1000}
    res = train_ddpg(cfg, tmp_path, progress=False)
    assert len(batches) == 5
    random_share = []
    for batch in batches:
        taken = batch.reshape(-1)
        with torch.no_grad():
            own = res.actor(taken.select("observation", "desired_goal").clone())["action"]
        random_share.append(float((~torch.isclose(own, taken["action"], atol=1e-5).all(-1)).float().mean()))
    assert random_share[0] == 1.0 and 0.2 < random_share[1] < 0.8 and random_share[2:] == [0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="random_eps_final .* needs random_eps_frames >= 1"):
        DDPGConfig.from_dict({**cfg, "random_eps_frames": 0})
    with pytest.raises(ValueError, match="random_eps_frames .* needs random_eps_final"):
        DDPGConfig.from_dict({**cfg, "random_eps_final": None})
    with pytest.raises(ValueError, match="random_eps_final must be None or in"):
        DDPGConfig.from_dict({**cfg, "random_eps_final": 1.5})


def test_random_repeat_trains_and_resumes_exactly(tmp_path):
    """``random_repeat=4``: the run trains, and a run resumed from its mid checkpoint ends with the same weights."""
    cfg = {**TINY, "total_frames": 300, "checkpoint_every": 100, "eval_every": 1000, "eval_episodes": 1,
           "random_eps": 0.1, "random_repeat": 4}
    full = train_ddpg(cfg, tmp_path / "full", progress=False)
    train_ddpg({**cfg, "total_frames": 150}, tmp_path / "part", progress=False)
    resumed = train_ddpg(cfg, tmp_path / "part", progress=False, extend=True)
    assert full.frames == resumed.frames == 300
    for a, b in zip(full.actor.parameters(), resumed.actor.parameters(), strict=True):
        assert torch.equal(a, b)
    with pytest.raises(ValueError, match="random_repeat must be >= 1"):
        DDPGConfig.from_dict({**cfg, "random_repeat": 0})


def test_policy_delay_steps_the_actor_on_every_kth_update(tmp_path):
    """``policy_delay=3`` with 4 updates per cycle: the actor steps on updates 0 and 3 of each cycle."""
    cfg = {**TINY, "total_frames": 200, "checkpoint_every": 0, "eval_every": 1000, "eval_episodes": 1}
    steps = {}
    for delay in (1, 3):
        train_ddpg({**cfg, "policy_delay": delay}, tmp_path / str(delay), progress=False)
        state = torch.load(tmp_path / str(delay) / "checkpoint.pt", weights_only=False)
        steps[delay] = {name: {float(s["step"]) for s in state[name]["state"].values()}
                        for name in ("optim_actor", "optim_critic")}
    cycles = 200 // 50
    assert steps[1] == {"optim_actor": {4.0 * cycles}, "optim_critic": {4.0 * cycles}}
    assert steps[3] == {"optim_actor": {2.0 * cycles}, "optim_critic": {4.0 * cycles}}
    with pytest.raises(ValueError, match="policy_delay must be >= 1"):
        DDPGConfig.from_dict({**cfg, "policy_delay": 0})


def _build_loss_state(cfg):
    """The loss state of a fresh run of ``cfg`` (the seeded initial weights)."""
    import numpy as np

    from tbc.envs import make_env
    from tbc.training.ddpg import _build

    config = DDPGConfig.from_dict(cfg)
    torch.manual_seed(config.seed)
    np.random.seed(config.seed)
    env = make_env(config.env_id)
    _, _, loss, *_ = _build(config, env)
    env.close()
    return loss.state_dict()


def test_stop_at_the_first_evaluation_after_pretraining_resumes_exactly(tmp_path, monkeypatch):
    """A run stopped at its first evaluation (frame 0, after BC pre-training) is not pre-trained again."""
    import tbc.training.ddpg as ddpg_module
    from tbc.pipeline import make_demo_buffer

    real = ddpg_module.evaluate_policy
    calls = []

    def first_eval_succeeds(*args, **kwargs):
        ev = real(*args, **kwargs)
        calls.append(None)
        return {**ev, "success": 1.0 if len(calls) == 1 else 0.0}

    monkeypatch.setattr(ddpg_module, "evaluate_policy", first_eval_succeeds)
    demos = _scripted_demo()
    cfg = {**TINY, "total_frames": 200, "checkpoint_every": 0, "demo_batch_size": 8, "pretrain_updates": 20,
           "pretrain_actor": "bc", "eval_every": 100, "anchor_coef": 1.0}  # the anchor's reference is saved too
    ref = train_ddpg(cfg, tmp_path / "ref", demo_buffer=make_demo_buffer(demos, batch_size=8), progress=False)
    calls.clear()
    stopped = train_ddpg(cfg, tmp_path / "run", demo_buffer=make_demo_buffer(demos, batch_size=8), progress=False,
                         stop_at_success=0.9)
    assert stopped.frames == 0 and stopped.extra["stopped_at_success"] == 1.0
    calls[:] = [None]
    resumed = train_ddpg(cfg, tmp_path / "run", demo_buffer=make_demo_buffer(demos, batch_size=8), progress=False)
    assert resumed.curve == ref.curve
    assert _same(_weights(tmp_path / "ref")[0], _weights(tmp_path / "run")[0])


def test_extend_a_finished_run(tmp_path):
    cfg = {**TINY, "total_frames": 200, "eval_every": 100, "checkpoint_every": 0}
    first = train_ddpg(cfg, tmp_path, progress=False)
    assert first.frames == 200 and [x for x, _ in first.curve] == [0, 100, 200]
    with pytest.raises(ValueError, match="different config"):
        train_ddpg({**cfg, "total_frames": 300}, tmp_path, progress=False)
    with pytest.raises(ValueError, match="different config"):  # only total_frames may differ
        train_ddpg({**cfg, "total_frames": 300, "batch_size": 16}, tmp_path, progress=False, extend=True)
    more = train_ddpg({**cfg, "total_frames": 300}, tmp_path, progress=False, extend=True)
    assert more.frames == 300
    assert more.curve[:3] == first.curve and [x for x, _ in more.curve] == [0, 100, 200, 300]


def test_stop_at_success_stops_then_resumes_exactly(tmp_path, monkeypatch):
    import tbc.training.ddpg as ddpg_module

    real = ddpg_module.evaluate_policy
    calls = []

    def second_eval_succeeds(*args, **kwargs):  # the real evaluation (same RNG use), success forced on call 2
        ev = real(*args, **kwargs)
        calls.append(None)
        return {**ev, "success": 1.0 if len(calls) == 2 else 0.0}

    monkeypatch.setattr(ddpg_module, "evaluate_policy", second_eval_succeeds)
    cfg = {**TINY, "checkpoint_every": 0}
    train_ddpg(cfg, tmp_path / "ref", progress=False)
    calls.clear()
    stopped = train_ddpg(cfg, tmp_path / "run", progress=False, stop_at_success=0.9)
    assert stopped.frames == 200 and [x for x, _ in stopped.curve] == [0, 200]
    assert stopped.extra["stopped_at_success"] == 1.0
    saved = json.loads((tmp_path / "run" / "curve.json").read_text())
    assert saved["finished"] is False and saved["stopped_at_success"] == 1.0
    calls[:] = [None, None]  # the resumed run's first evaluation is the third overall
    resumed = train_ddpg(cfg, tmp_path / "run", progress=False)
    assert resumed.frames == 500 and resumed.extra["stopped_at_success"] is None
    ref, ref_curve = _weights(tmp_path / "ref")
    got, got_curve = _weights(tmp_path / "run")
    assert got_curve == ref_curve
    assert _same(ref, got)
    with pytest.raises(ValueError, match="stop_at_success must be a success rate"):
        train_ddpg(cfg, tmp_path / "bad", progress=False, stop_at_success=1.5)
