"""Translated episodes: transitions are consistent and HER-ready; trackers follow their targets."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from tbc.controllers.tracking import FetchTracker, YumiConstrainedTracker, tracker_parts
from tbc.models import PairedAutoencoder
from tbc.pipeline import build_translator


@pytest.fixture(scope="module")
def episode():
    torch.manual_seed(0)
    ae = PairedAutoencoder(28, 28)
    ae.fit_scalers(torch.randn(64, 28), torch.randn(64, 28))
    tr = build_translator("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0", ae)
    return tr, tr.run(seed=3)


def test_transitions_are_consistent(episode):
    tr, ep = episode
    t = ep.transitions
    assert ep.steps == t.shape[0] == 50
    torch.testing.assert_close(t["next", "observation"][:-1], t["observation"][1:])
    assert t["next", "done"][-1].item() and not t["next", "done"][:-1].any()
    assert t["next", "truncated"][-1].item()
    env = tr.student_env.unwrapped
    r = env.compute_reward(t["next", "achieved_goal"].numpy(), t["desired_goal"].numpy(), None)
    np.testing.assert_array_equal(r, t["next", "reward"].squeeze(-1).numpy())


def test_same_seed_same_episode(episode):
    tr, ep = episode
    again = tr.run(seed=3)
    torch.testing.assert_close(again.transitions["action"], ep.transitions["action"])


def test_trackers_move_towards_targets():
    obs = torch.zeros(2, 33)
    td = TensorDict({"observation": obs, "target_grasp_centre": torch.tensor([[0.02, 0.0, -0.01]] * 2),
                     "target_left": torch.tensor([[0.0, 0.1, 0.0]] * 2), "target_right": torch.zeros(2, 3)}, [2])
    a = YumiConstrainedTracker(gain=1.0)(td)["action"]
    assert a.shape == (2, 4) and a[0, 1] > 0 and a[0, 3] < 0
    assert abs(a[0, 0].item() - (2 * (0.1 - 0.05) / 0.15 - 1)) < 1e-6
    with pytest.raises(ValueError, match="gain"):
        FetchTracker(gain=0)
    with pytest.raises(ValueError, match="no tracking controller"):
        tracker_parts("Robby")


def test_yumi_tracker_squeezes_decoded_grasps():
    """Decoded gaps below ``squeeze_below`` become the closing command; wider ones are tracked as they are."""
    gaps = torch.tensor([0.07, 0.12])  # a box between the grippers, and open grippers
    td = TensorDict({"observation": torch.zeros(2, 33), "target_grasp_centre": torch.zeros(2, 3),
                     "target_left": torch.stack([torch.zeros(2), gaps, torch.zeros(2)], dim=-1),
                     "target_right": torch.zeros(2, 3)}, [2])
    plain = YumiConstrainedTracker()(td.clone())["action"][:, 0]
    squeezed = YumiConstrainedTracker(squeeze_below=0.085)(td.clone())["action"][:, 0]
    torch.testing.assert_close(plain, 2 * (gaps - 0.05) / 0.15 - 1)
    assert squeezed[0].item() == -1.0 and squeezed[1].item() == pytest.approx(plain[1].item())
    half = YumiConstrainedTracker(squeeze_below=0.085, squeeze_gap=0.125)(td.clone())["action"][:, 0]
    assert half[0].item() == pytest.approx(0.0)
    for bad in (0.0, -0.1, True):
        with pytest.raises(ValueError, match="squeeze_below"):
            YumiConstrainedTracker(squeeze_below=bad)
    with pytest.raises(ValueError, match="squeeze_gap"):
        YumiConstrainedTracker(squeeze_below=0.08, squeeze_gap=0.3)
    ae = PairedAutoencoder(28, 28)
    ae.fit_scalers(torch.randn(50, 28), torch.randn(50, 28))
    with pytest.raises(ValueError, match="YumiConstrained tracker"):
        build_translator("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0", ae, squeeze_below=0.08)


def test_tracker_feedforward_adds_the_targets_step():
    """feedforward x (the target's last step) / pos_scale is added to the proportional command."""
    step = torch.tensor([[0.004, -0.002, 0.001]])
    yumi = TensorDict({"observation": torch.zeros(1, 33), "target_grasp_centre": torch.tensor([[0.01, 0.0, 0.0]]),
                       "target_left": torch.tensor([[0.0, 0.06, 0.0]]), "target_right": torch.zeros(1, 3),
                       "target_grasp_centre_step": step}, [1])
    fetch = TensorDict({"observation": torch.zeros(1, 25), "target_grip": torch.tensor([[0.01, 0.0, 0.0]]),
                        "target_fingers": torch.zeros(1, 2), "target_grip_step": step}, [1])
    for cls, td, cols in ((YumiConstrainedTracker, yumi, slice(1, 4)), (FetchTracker, fetch, slice(0, 3))):
        plain = cls(gain=0.5)(td.clone())["action"][0, cols]
        fed = cls(gain=0.5, feedforward=2.0)(td.clone())["action"][0, cols]
        torch.testing.assert_close(fed - plain, 2.0 * step[0] / 0.05)
        assert cls(feedforward=1.0).in_keys[-1] == f"{cls.position_key}_step"
        assert cls.position_key + "_step" not in cls().in_keys
        with pytest.raises(KeyError, match="_step"):
            cls(feedforward=1.0)(td.exclude(f"{cls.position_key}_step"))
        for bad in (-0.5, True, "1"):
            with pytest.raises(ValueError, match="feedforward"):
                cls(feedforward=bad)


def test_translator_gives_the_tracker_its_targets_step():
    """With feedforward the tracker sees its target's change since the last step: 0 first and while held."""
    torch.manual_seed(0)
    ae = PairedAutoencoder(28, 36)
    ae.fit_scalers(torch.randn(64, 28), torch.randn(64, 36))
    tr = build_translator("tbc/FetchPush-v0", "tbc/YumiConstrainedPush-v0", ae, hold=True, feedforward=1.0)
    assert tr.tracker.feedforward == 1.0
    seen, tracker = [], tr.tracker

    class Logging:
        feedforward, position_key, step_key = tracker.feedforward, tracker.position_key, tracker.step_key

        def __call__(self, td):
            seen.append((tr.teacher.phase(0), td.get("target_grasp_centre").clone(),
                         td.get("target_grasp_centre_step").clone()))
            return tracker(td)

    tr.tracker = Logging()
    tr.run(seed=0)
    assert torch.equal(seen[0][2], torch.zeros(1, 3))
    for i in range(1, len(seen)):
        torch.testing.assert_close(seen[i][2], seen[i][1] - seen[i - 1][1])
        if seen[i][0] == "hold" and seen[i - 1][0] == "hold":
            assert torch.equal(seen[i][2], torch.zeros(1, 3))
    assert any(s[2].abs().sum() > 0 for s in seen) and any(s[0] == "hold" for s in seen)


def test_translator_feeds_forward_the_teachers_own_motion():
    """feedforward_source="teacher": the step is the teacher's grip displacement (0 first, while held, when done)."""
    torch.manual_seed(0)
    ae = PairedAutoencoder(28, 36)
    ae.fit_scalers(torch.randn(64, 28), torch.randn(64, 36))
    tr = build_translator("tbc/FetchPush-v0", "tbc/YumiConstrainedPush-v0", ae, hold=True, feedforward=1.0,
                          feedforward_source="teacher")
    seen, tracker, last = [], tr.tracker, {}

    class Logging:
        feedforward, position_key, step_key = tracker.feedforward, tracker.position_key, tracker.step_key

        def __call__(self, td):
            grip = torch.as_tensor(tr.teacher_env.unwrapped.robot.grip_pos(tr.teacher_env.unwrapped.data).copy(),
                                   dtype=torch.float32)
            seen.append((tr.teacher.phase(0), grip - last.get("grip", grip), td.get("target_grasp_centre_step")[0]))
            last["grip"] = grip
            return tracker(td)

    tr.tracker = Logging()
    tr.run(seed=0)
    assert torch.equal(seen[0][2], torch.zeros(3))
    for phase, moved, step in seen[1:]:
        torch.testing.assert_close(step, torch.zeros(3) if phase == "hold" else moved)
    assert any(s[2].abs().sum() > 0 for s in seen)
    with pytest.raises(ValueError, match="feedforward_source"):
        build_translator("tbc/FetchPush-v0", "tbc/YumiConstrainedPush-v0", ae, feedforward=1.0,
                         feedforward_source="decoded")


def test_object_anchored_translation_aims_at_the_teachers_object():
    """With anchor=True the grasp-point target is the teacher's real object minus the decoded offset."""
    from tbc.controllers.tracking import object_anchor_parts

    ae = PairedAutoencoder(28, 36)  # observation + desired goal of each robot
    ae.fit_scalers(torch.randn(64, 28), torch.randn(64, 36))
    tr = build_translator("tbc/FetchPush-v0", "tbc/YumiConstrainedPush-v0", ae, anchor=True)
    assert tr.anchor == ("target_object_rel", object_anchor_parts("YumiConstrained")[1])
    t_obs, _ = tr.teacher_env.reset(seed=4)
    td_t = TensorDict({k: torch.as_tensor(v).unsqueeze(0) for k, v in t_obs.items()}, [1])
    tr.cross_decode(td_t)
    td_s = td_t.select(*tr.cross_decode.parts).clone()
    before = td_s.clone()
    tr._anchor_on_teacher_object(td_s, t_obs)
    t_robot, s_robot = tr.teacher_env.unwrapped.robot, tr.student_env.unwrapped.robot
    obj = torch.as_tensor(s_robot.to_world(t_robot.to_table(t_obs["achieved_goal"])), dtype=torch.float32)
    torch.testing.assert_close(td_s["target_grasp_centre"][0], obj - before["target_object_rel"][0])
    shift = td_s["target_grasp_centre"] - before["target_grasp_centre"]
    for key in ("target_left", "target_right"):  # the fingers move with the grasp centre: same gap
        torch.testing.assert_close(td_s[key] - before[key], shift)
    assert tr.run(seed=1).steps == 50
    with pytest.raises(ValueError, match="anchor needs the CrossDecode parts"):
        type(tr)(tr.teacher_env, tr.teacher, tr.student_env, tr.cross_decode, tr.tracker,
                 anchor=("nope", ("target_grasp_centre",)))


def test_hold_keeps_the_targets_while_the_teacher_holds():
    """With hold=True the tracker sees the last pre-hold targets for as long as the teacher is in 'hold'."""
    torch.manual_seed(0)
    ae = PairedAutoencoder(28, 36)
    ae.fit_scalers(torch.randn(64, 28), torch.randn(64, 36))
    tr = build_translator("tbc/FetchPush-v0", "tbc/YumiConstrainedPush-v0", ae, hold=True)
    keys = tuple(tracker_parts("YumiConstrained"))
    assert tr.hold == (("hold",), keys)
    seen, tracker = [], tr.tracker

    def logging_tracker(td):
        seen.append((tr.teacher.phase(0), {k: td.get(k).clone() for k in keys}))
        return tracker(td)

    tr.tracker = logging_tracker
    tr.run(seed=0)
    phases = [p for p, _ in seen]
    assert "hold" in phases and phases[0] != "hold"
    first = phases.index("hold")
    end = next((i for i in range(first, len(phases)) if phases[i] != "hold"), len(phases))
    assert end - first >= 2
    for i in range(first, end):
        for k in keys:
            assert torch.equal(seen[i][1][k], seen[first - 1][1][k])
    assert any(not torch.equal(seen[i][1]["target_grasp_centre"], seen[i - 1][1]["target_grasp_centre"])
               for i in range(1, first))
    tr_free = build_translator("tbc/FetchPush-v0", "tbc/YumiConstrainedPush-v0", ae)
    assert tr_free.hold is None


def test_hold_validation():
    from tbc.pipeline import Translator

    torch.manual_seed(0)
    ae = PairedAutoencoder(28, 36)
    ae.fit_scalers(torch.randn(64, 28), torch.randn(64, 36))
    tr = build_translator("tbc/FetchPush-v0", "tbc/YumiConstrainedPush-v0", ae)
    with pytest.raises(ValueError, match="not phases"):
        Translator(tr.teacher_env, tr.teacher, tr.student_env, tr.cross_decode, tr.tracker,
                   hold=(("rest",), ("target_grasp_centre",)))
    with pytest.raises(ValueError, match="hold needs the CrossDecode parts"):
        Translator(tr.teacher_env, tr.teacher, tr.student_env, tr.cross_decode, tr.tracker,
                   hold=(("hold",), ("nope",)))


def test_parked_at_start_shows_the_translation_the_object_where_it_will_appear():
    torch.manual_seed(0)
    ae = PairedAutoencoder(28, 28)
    ae.fit_scalers(torch.randn(64, 28), torch.randn(64, 28))
    tr = build_translator("tbc/FetchPickAndPlaceButton-v0", "tbc/FetchPickAndPlaceButton-v0", ae,
                          parked_at_start=True, press_dwell=2)
    assert tr.teacher.press_dwell == 2
    u = tr.teacher_env.unwrapped
    obs, _ = tr.teacher_env.reset(seed=5)
    assert not u.task.pressed and obs["achieved_goal"][2] < u.robot.table_top_center[2] - 0.1  # parked
    view = tr._translation_view(obs)
    start = u.robot.to_world(u.task.start_pose()[0])
    np.testing.assert_allclose(view["achieved_goal"], start, atol=1e-6)
    np.testing.assert_allclose(view["observation"][3:6], start, atol=1e-6)  # Fetch: object position
    np.testing.assert_array_equal(view["observation"][0:3], obs["observation"][0:3])  # the robot as it is
    assert obs["achieved_goal"][2] < u.robot.table_top_center[2] - 0.1  # the teacher's own view is untouched
    # once the object is out, the translation sees the real observation
    u.task.pressed = True
    assert tr._translation_view(obs) is obs
    ep = tr.run(seed=5)
    assert ep.steps == 80
    with pytest.raises(ValueError, match="parked_at_start"):
        build_translator("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0", ae, parked_at_start=True)


def test_blocked_command_is_what_a_surface_refused():
    """Fetch's commanded displacement minus the motion it made: small in free air, the push at the table."""
    import gymnasium as gym

    env = gym.make("tbc/FetchPickAndPlace-v0")
    u = env.unwrapped
    env.reset(seed=0)
    down = np.array([0.0, 0.0, -1.0, -1.0])
    np.testing.assert_allclose(u.robot.commanded_displacement(down), [0.0, 0.0, -0.05])
    residuals = []
    for _ in range(15):
        before = u.robot.grip_pos(u.data).copy()
        env.step(down)
        residuals.append(before + u.robot.commanded_displacement(down) - u.robot.grip_pos(u.data))
    assert abs(residuals[1][2]) < 0.03  # moving freely: most of the command is carried out
    assert residuals[-1][2] < -0.045 and np.abs(residuals[-1][:2]).max() < 0.005  # on the table: all refused
    assert gym.make("tbc/YumiConstrainedPickAndPlace-v0").unwrapped.robot.commanded_displacement(down) is None


def test_blocked_validation():
    torch.manual_seed(0)
    ae = PairedAutoencoder(28, 33)
    ae.fit_scalers(torch.randn(64, 28), torch.randn(64, 33))
    tr = build_translator("tbc/FetchPickAndPlaceButton-v0", "tbc/YumiConstrainedPickAndPlaceButton-v0", ae,
                          blocked_phases=("press",))
    assert tr.blocked == (("press",), ("target_grasp_centre", "target_left", "target_right"))
    with pytest.raises(ValueError, match="blocked phases"):
        build_translator("tbc/FetchPickAndPlaceButton-v0", "tbc/YumiConstrainedPickAndPlaceButton-v0", ae,
                         blocked_phases=("pressing",))
    ae_y = PairedAutoencoder(33, 33)
    ae_y.fit_scalers(torch.randn(64, 33), torch.randn(64, 33))
    with pytest.raises(ValueError, match="Cartesian displacements"):
        build_translator("tbc/YumiConstrainedPickAndPlaceButton-v0", "tbc/YumiConstrainedPickAndPlaceButton-v0", ae_y,
                         blocked_phases=("press",))


def test_teacher_path_oracle_targets_the_teachers_grip_point(monkeypatch):
    """benchmarks/zero_shot_oracle.py: the target is the teacher's grip point in the student's frame, at the gap."""
    from pathlib import Path

    import gymnasium as gym

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parent.parent / "benchmarks"))
    from zero_shot_oracle import TeacherPathOracle

    from tbc.pipeline import Translator
    from tbc.teachers import make_teacher

    te, se = gym.make("tbc/FetchPush-v0"), gym.make("tbc/YumiConstrainedPush-v0")
    oracle = TeacherPathOracle(te, se, gap=0.07)
    spec = se.unwrapped.task.sample_spec(np.random.default_rng(5), se.unwrapped.robot)
    obs, _ = te.reset(seed=5, options={"task": spec})
    for _ in range(3):
        obs, *_ = te.step(te.action_space.sample())
    td = oracle(TensorDict({k: torch.as_tensor(v).unsqueeze(0) for k, v in obs.items()}, [1]))
    t, s = te.unwrapped.robot, se.unwrapped.robot
    want = s.to_world(t.to_table(t.grip_pos(te.unwrapped.data)))
    np.testing.assert_allclose(td["target_grasp_centre"][0].numpy(), want, atol=1e-6)
    assert (td["target_left"] - td["target_right"]).norm().item() == pytest.approx(0.07, abs=1e-6)
    tr = Translator(te, make_teacher(te), se, oracle, YumiConstrainedTracker(feedforward=1.0))
    ep = tr.run(seed=5)
    assert ep.steps == 50 and 0.0 <= ep.min_grip_object_distance < 0.5


def test_teacher_path_oracle_one_gripper_push_and_direction_breakdown(monkeypatch):
    """One-gripper pushes put the right (side +1) or left (-1) gripper on the grip point; the breakdown bins by angle."""
    from pathlib import Path

    import gymnasium as gym

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parent.parent / "benchmarks"))
    from _common import by_push_direction
    from zero_shot_oracle import TeacherPathOracle

    te, se = gym.make("tbc/FetchPush-v0"), gym.make("tbc/YumiConstrainedPush-v0")
    obs, _ = te.reset(seed=3)
    td0 = TensorDict({k: torch.as_tensor(v).unsqueeze(0) for k, v in obs.items()}, [1])
    t, s = te.unwrapped.robot, se.unwrapped.robot
    grip = s.to_world(t.to_table(t.grip_pos(te.unwrapped.data)))
    oracle = TeacherPathOracle(te, se, gap=0.18)
    for side, pusher in ((1.0, "target_right"), (-1.0, "target_left")):
        oracle.side = side
        td = oracle(td0.clone())
        np.testing.assert_allclose(td[pusher][0].numpy(), grip, atol=1e-6)
        assert (td["target_left"] - td["target_right"]).norm().item() == pytest.approx(0.18, abs=1e-6)
    # rows: success, success_any, start-to-goal xy, final error xy
    rows = [(True, True, np.array([0.1, 0.0]), np.array([0.02, 0.0])),     # along x, pushed 2 cm past
            (False, True, np.array([0.0, -0.2]), np.array([0.0, 0.03])),    # along -y, 3 cm short
            (True, True, np.array([0.01, 0.01]), np.array([0.0, 0.0]))]     # within 5 cm: left out
    out = by_push_direction("k", rows)
    assert out["k/angle0-30/episodes"] == 1 and out["k/angle0-30/along_median"] == pytest.approx(0.02)
    assert out["k/angle60-90/success_last"] == 0.0 and out["k/angle60-90/along_median"] == pytest.approx(-0.03)
    assert "k/angle30-60/episodes" not in out


@pytest.mark.parametrize("robot", ["Fetch", "Hand", "YumiConstrained", "Yumi"])
def test_object_offset_slice_is_object_minus_the_observed_grasp_point(robot):
    """Each robot's ``object_offset`` slice holds ``object - grasp point`` (the Hand's: its palm)."""
    import gymnasium as gym

    from tbc.envs import object_offset_slice

    env = gym.make(f"tbc/{robot}Push-v0")
    obs, _ = env.reset(seed=1)
    u = env.unwrapped
    point = u.robot.palm_pos(u.data) if robot == "Hand" else u.robot.grip_pos(u.data)
    start, stop = object_offset_slice(robot)
    np.testing.assert_allclose(obs["observation"][start:stop], obs["achieved_goal"] - point, atol=1e-5)
    with pytest.raises(ValueError, match="unknown robot 'Baxter'"):
        object_offset_slice("Baxter")


def test_retry_moves_the_teachers_object_to_the_students_when_the_teacher_is_done():
    """retry=True: in the teacher's hold phase with the student's object off its goal, the teacher's object
    goes to the student's (table-frame x, y), so the teacher plans a correction."""
    ae = PairedAutoencoder(28, 36)
    ae.fit_scalers(torch.randn(64, 28), torch.randn(64, 36))
    tr = build_translator("tbc/FetchPush-v0", "tbc/YumiConstrainedPush-v0", ae, anchor=True, hold=True, retry=True)
    tu, su = tr.teacher_env.unwrapped, tr.student_env.unwrapped
    spec = su.task.sample_spec(np.random.default_rng(3), su.robot)
    t_obs, _ = tr.teacher_env.reset(seed=3, options={"task": spec})
    s_obs, _ = tr.student_env.reset(seed=3, options={"task": spec})
    s_obs = dict(s_obs)
    s_obs["achieved_goal"] = (su.robot.to_world(np.array([0.07, -0.04, 0.025]))).astype(np.float32)
    z = tu.robot.to_table(t_obs["achieved_goal"])[2]
    new = tr._move_teacher_object(s_obs)
    np.testing.assert_allclose(tu.robot.to_table(new["achieved_goal"]), [0.07, -0.04, z], atol=1e-6)
    np.testing.assert_allclose(tu.task.object_state(tu.data).velp, 0.0)
    assert tr._student_off(s_obs) == (np.linalg.norm(s_obs["achieved_goal"] - s_obs["desired_goal"]) > 0.05)
    # an untrained translation leaves the student's object where it is: the teacher finishes and retries
    episodes = [tr.run(seed=s) for s in range(3)]
    assert any(ep.retries > 0 for ep in episodes if "hold" in ep.teacher_phases)
    plain = build_translator("tbc/FetchPush-v0", "tbc/YumiConstrainedPush-v0", ae, anchor=True, hold=True)
    assert plain.run(seed=0).retries == 0


def test_sync_object_puts_the_teachers_object_on_the_students_before_every_teacher_step():
    """sync_object=True: from its second step on, the teacher acts with its object at the student's (x, y)."""
    ae = PairedAutoencoder(28, 36)
    ae.fit_scalers(torch.randn(64, 28), torch.randn(64, 36))
    tr = build_translator("tbc/FetchPush-v0", "tbc/YumiConstrainedPush-v0", ae, anchor=True, sync_object=True)
    tu, su = tr.teacher_env.unwrapped, tr.student_env.unwrapped
    seen, student = [], []
    act, step = tr.teacher.act, tr.student_env.step

    def recording_act(t_obs, first=False):
        seen.append(tu.robot.to_table(tu.task.object_state(tu.data).pos)[:2].copy())
        return act(t_obs, first=first)

    def recording_step(action):
        out = step(action)
        student.append(su.robot.to_table(np.asarray(out[0]["achieved_goal"], dtype=np.float64))[:2])
        return out

    tr.teacher.act, tr.student_env.step = recording_act, recording_step
    ep = tr.run(seed=4)
    assert ep.steps == len(student) and len(seen) >= 10
    np.testing.assert_allclose(np.array(seen[1:]), np.array(student[:len(seen) - 1]), atol=1e-5)
    with pytest.raises(TypeError, match="sync_object must be a bool, got int"):
        build_translator("tbc/FetchPush-v0", "tbc/YumiConstrainedPush-v0", ae, sync_object=1)


def test_move_object_checks_its_input():
    import gymnasium as gym

    env = gym.make("tbc/FetchPush-v0").unwrapped
    with pytest.raises(RuntimeError, match="call reset"):
        env.move_object(np.zeros(3))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"finite \(3,\) table-frame position"):
        env.move_object(np.array([0.0, np.nan, 0.0]))


def test_pusher_gap_puts_one_gripper_on_the_decoded_grasp_point():
    ae = PairedAutoencoder(28, 36)
    ae.fit_scalers(torch.randn(64, 28), torch.randn(64, 36))
    tr = build_translator("tbc/FetchPush-v0", "tbc/YumiConstrainedPush-v0", ae, anchor=True, pusher_gap=0.18)
    point = torch.tensor([[0.1, 0.2, 0.45]])
    for side, pusher in ((1.0, "target_right"), (-1.0, "target_left")):
        td = TensorDict({"target_grasp_centre": point.clone(), "target_left": point.clone(),
                         "target_right": point.clone()}, [1])
        tr._place_pusher(td, side)
        torch.testing.assert_close(td[pusher], point)  # the pusher on the decoded point
        other = "target_left" if pusher == "target_right" else "target_right"
        torch.testing.assert_close(td[other] - td[pusher], torch.tensor([[0.0, side * 0.18, 0.0]]))
        torch.testing.assert_close(td["target_grasp_centre"], (td["target_left"] + td["target_right"]) / 2)
    ep = tr.run(seed=0)
    assert ep.steps == 50
    from tbc.controllers.diff_ik import pusher_gripper_targets

    with pytest.raises(ValueError, match="side must be -1, 0 or"):
        pusher_gripper_targets([0.0, 0.0, 0.0], 0.1, 0.5)
    with pytest.raises(ValueError, match=r"pusher_gap must be None or a gap in \(0.05, 0.2\) m, got 0.5"):
        build_translator("tbc/FetchPush-v0", "tbc/YumiConstrainedPush-v0", ae, pusher_gap=0.5)
    fetch_ae = PairedAutoencoder(28, 28)
    fetch_ae.fit_scalers(torch.randn(64, 28), torch.randn(64, 28))
    with pytest.raises(ValueError, match="pusher_gap is an option of YumiConstrained students, not of 'Fetch'"):
        build_translator("tbc/FetchPush-v0", "tbc/FetchPushSphere-v0", fetch_ae, pusher_gap=0.18)
