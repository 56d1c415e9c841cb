"""angioforce.env.NavigationEnv: the Gymnasium API contract (reset, step, spaces, seeding,
determinism), the reward's parts, pickling and bad settings (docs/embedding.md, "Python")."""

import os
import pickle

import numpy as np
import pytest

import angioforce
from angioforce import env as afenv
from angioforce.spaces import HAVE_GYMNASIUM

# a coarser wire keeps the tests short; the task is the same
FAST = {"instrument.n_nodes": 60}


def make(**kw):
    kw.setdefault("overrides", FAST)
    return afenv.NavigationEnv("aortic-arch", **kw)


def test_spaces_have_shapes_and_bounds():
    e = make(max_insertion_speed=0.04, max_rotation_speed=2.0)
    assert e.action_space.shape == (2,)
    assert np.array_equal(e.action_space.low, [-0.04, -2.0])
    assert np.array_equal(e.action_space.high, [0.04, 2.0])
    assert e.observation_space.shape == (angioforce.OBS_SIZE,) == (15,)
    assert len(afenv.OBSERVATION_NAMES) == 15
    assert np.all(e.observation_space.low <= e.observation_space.high)
    if HAVE_GYMNASIUM:
        import gymnasium
        assert isinstance(e.action_space, gymnasium.spaces.Box)
        assert isinstance(e, gymnasium.Env)
    else:
        assert type(e.action_space).__name__ == "_Box"
    a = e.action_space.sample()
    assert e.action_space.contains(a)
    # the defaults (docs/embedding.md §6): 0.05 m/s, pi rad/s
    d = make()
    assert np.array_equal(d.action_space.high, [0.05, np.pi])
    assert d.settings["control_dt"] == 0.012 and d.settings["safe_force"] == 1.0


def test_reset_and_step_follow_the_gymnasium_api():
    e = make()
    obs, info = e.reset(seed=1)
    assert isinstance(obs, np.ndarray) and obs.shape == (15,) and obs.dtype == np.float64
    assert e.observation_space.contains(obs)
    assert isinstance(info, dict)
    out = e.step(np.array([0.05, 0.0]))
    assert len(out) == 5
    obs, reward, terminated, truncated, info = out
    assert obs.shape == (15,) and e.observation_space.contains(obs)
    assert isinstance(reward, float)
    assert isinstance(terminated, bool) and isinstance(truncated, bool)
    # info carries the forces of the last engine step
    for k in ("f_collision", "f_friction", "f_blood", "f_viscous", "f_sum", "f_fused",
              "f_proximal", "torque_proximal", "peak_wall_force"):
        assert isinstance(info[k], float) and np.isfinite(info[k]), k
    assert info["f_collision"] == e.report["f_collision"]
    assert isinstance(info["tip_branch"], str) and info["episode_steps"] == 1
    # one env step is control_dt of engine time: 12 steps of 1 ms, insertion 0.05 * 0.012 m
    assert obs[9] == pytest.approx(0.05 * 0.012, rel=1e-12)
    # actions are clipped to the bounds
    e.step([10.0, 0.0])
    assert obs[9] + 0.05 * 0.012 == pytest.approx(e.report["insertion"], rel=1e-12)


def rollout(e, seed, n, actions=None):
    obs, _ = e.reset(seed=seed)
    out = [obs]
    rewards = []
    for i in range(n):
        a = actions[i] if actions is not None else [0.05, 1.0]
        obs, r, term, trunc, _ = e.step(a)
        out.append(obs)
        rewards.append(r)
    return np.array(out), np.array(rewards)


def test_same_seed_same_episode_bit_for_bit():
    kw = dict(start_insertion=0.05, start_insertion_jitter=0.01, start_rotation_jitter=1.0)
    rng = np.random.default_rng(0)
    actions = rng.uniform([-0.05, -3], [0.05, 3], size=(20, 2))
    a, b = make(**kw), make(**kw)
    oa, ra = rollout(a, 7, 20, actions)
    ob, rb = rollout(b, 7, 20, actions)
    assert np.array_equal(oa, ob) and np.array_equal(ra, rb)
    # the same env reset with the same seed repeats itself
    oc, rc = rollout(a, 7, 20, actions)
    assert np.array_equal(oa, oc) and np.array_equal(ra, rc)
    # another seed starts elsewhere (jittered insertion and rotation)
    od, _ = rollout(a, 8, 0)
    assert not np.array_equal(oa[0], od[0])
    # an unseeded reset continues the generator: a new start, not the seeded one again
    a.reset(seed=7)
    o2, _ = a.reset()
    assert not np.array_equal(o2, oa[0])


def test_constructor_seed_is_used_by_the_first_reset():
    kw = dict(start_insertion=0.05, start_insertion_jitter=0.01, seed=3)
    o1, _ = make(**kw).reset()
    o2, _ = make(**kw).reset()
    o3, _ = make(**{**kw, "seed": None}).reset(seed=3)
    assert np.array_equal(o1, o2) and np.array_equal(o1, o3)


def test_reward_is_progress_along_the_path_without_force_above_the_limit():
    e = make(safe_force=1e6)
    _, info = e.reset(seed=0)
    d = info["path_distance"]
    for _ in range(10):
        _, r, _, _, info = e.step([0.05, 0.0])
        # expected: 100 per metre of path progress, nothing else
        assert r == pytest.approx(100.0 * (d - info["path_distance"]), rel=1e-12, abs=1e-15)
        d = info["path_distance"]
    # pushing in from the femoral access brings the tip closer to the arch
    assert info["path_distance"] < e.reset(seed=0)[1]["path_distance"]


def test_force_above_the_safe_limit_is_penalised():
    # a limit of 0 N: every newton of peak wall force costs force_penalty
    e = make(safe_force=1e-12, force_penalty=2.0, start_insertion=0.1)
    _, info = e.reset(seed=0)
    seen = False
    for _ in range(40):
        d = info["path_distance"]
        _, r, _, _, info = e.step([0.05, 0.0])
        expected = 100.0 * (d - info["path_distance"]) - 2.0 * max(
            0.0, info["peak_wall_force"] - 1e-12)
        assert r == pytest.approx(expected, rel=1e-9, abs=1e-12)
        seen |= info["peak_wall_force"] > 0.0
    assert seen, "the wire never touched the wall; the penalty was not exercised"


def test_path_distance_along_the_tree():
    e = make(target_depth=0.02)
    t = e._task.target_branch_index
    # expected: 0 at the target point; along one branch the distance changes by the arc moved
    assert e.path_distance(t, 0.02) == 0.0
    assert e.path_distance(t, 0.05) == pytest.approx(0.03, abs=1e-15)
    assert e.path_distance(0, 0.0) - e.path_distance(0, 0.05) == pytest.approx(0.05, abs=1e-12)
    # a side branch off the route (left subclavian) is farther the deeper the tip goes in
    names = angioforce.Simulation("aortic-arch", FAST).branches
    lsa = names.index("left-subclavian")
    assert e.path_distance(lsa, 0.03) - e.path_distance(lsa, 0.01) == pytest.approx(0.02,
                                                                                   abs=1e-12)


def test_truncation_and_termination():
    e = make(max_episode_steps=3)
    e.reset(seed=0)
    flags = [e.step([0.0, 0.0])[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]
    # a tolerance larger than the whole route: success at once, with the bonus
    e = make(target_tolerance=10.0, success_reward=10.0)
    _, info = e.reset(seed=0)
    d = info["path_distance"]
    _, r, term, trunc, info = e.step([0.0, 0.0])
    assert term and not trunc and info["success"]
    assert r == pytest.approx(10.0 + 100.0 * (d - info["path_distance"]), rel=1e-12)


def test_pickle_rebuilds_from_scenario_and_seed(source_dir):
    path = os.path.join(source_dir, "scenarios", "aortic-arch.json")
    e = afenv.make_env(path, seed=11, overrides=FAST, start_insertion_jitter=0.01)
    o1, _ = e.reset()
    e.step([0.05, 0.0])
    e2 = pickle.loads(pickle.dumps(e))
    assert e2.settings == e.settings
    o2, _ = e2.reset()
    assert np.array_equal(o1, o2)


@pytest.mark.parametrize("kw,exc,needle", [
    (dict(target_branch="no-such-branch"), angioforce.InputError, "no-such-branch"),
    (dict(control_dt=0.0), angioforce.InputError, "control_dt"),
    (dict(max_insertion_speed=-1.0), angioforce.InputError, "max_insertion_speed"),
    (dict(start_insertion=5.0), angioforce.InputError, "start_insertion"),
    (dict(no_such_setting=1), TypeError, "no_such_setting"),
    (dict(safe_force="strong"), TypeError, "safe_force"),
])
def test_bad_settings_raise_with_a_message_naming_them(kw, exc, needle):
    with pytest.raises(exc, match=needle):
        make(**kw)


def test_bad_actions_and_options():
    e = make()
    e.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        e.step([0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="options"):
        e.reset(options={"nope": 1})
    # a non-finite action is a zero action, never a non-finite state
    obs, *_ = e.step([np.nan, np.inf])
    assert np.isfinite(obs).all()
