"""angioforce.env.VectorEnv: K tasks in C++ threads give exactly what K NavigationEnvs give,
whatever the thread count; same-step autoreset; the GIL is released while they run."""

import pickle
import threading
import time

import numpy as np
import pytest

from angioforce import env as afenv

FAST = {"instrument.n_nodes": 60}
KW = dict(overrides=FAST, start_insertion=0.05, start_insertion_jitter=0.01,
          start_rotation_jitter=1.0)


def actions(k, n, seed=0):
    return np.random.default_rng(seed).uniform([-0.05, -3.0], [0.05, 3.0], size=(n, k, 2))


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_vector_equals_single_envs_bit_for_bit(threads):
    k, n = 5, 15
    acts = actions(k, n)
    v = afenv.VectorEnv(k, "aortic-arch", threads=threads, **KW)
    assert v.threads == threads and v.num_envs == k
    assert v.observation_space.shape == (k, 15) and v.action_space.shape == (k, 2)
    assert v.single_observation_space.shape == (15,) and v.single_action_space.shape == (2,)
    obs, _ = v.reset(seed=100)
    singles = [afenv.NavigationEnv("aortic-arch", **KW) for _ in range(k)]
    ref = np.array([e.reset(seed=100 + i)[0] for i, e in enumerate(singles)])
    assert np.array_equal(obs, ref)
    for j in range(n):
        obs, rew, term, trunc, info = v.step(acts[j])
        outs = [e.step(acts[j, i]) for i, e in enumerate(singles)]
        assert np.array_equal(obs, np.array([o[0] for o in outs]))
        assert np.array_equal(rew, np.array([o[1] for o in outs]))
        assert np.array_equal(info["f_collision"], np.array([o[4]["f_collision"] for o in outs]))
        assert not term.any() and not trunc.any()


def test_same_step_autoreset_keeps_the_final_observation():
    k = 3
    v = afenv.VectorEnv(k, "aortic-arch", threads=2, max_episode_steps=2, **KW)
    singles = [afenv.NavigationEnv("aortic-arch", max_episode_steps=2, **KW) for _ in range(k)]
    v.reset(seed=5)
    for i, e in enumerate(singles):
        e.reset(seed=5 + i)
    a = np.full((k, 2), [0.05, 0.5])
    v.step(a)
    for i, e in enumerate(singles):
        e.step(a[i])
    obs, _, term, trunc, info = v.step(a)
    finals = [e.step(a[i]) for i, e in enumerate(singles)]
    assert trunc.all() and not term.any() and info["_final_observation"].all()
    assert np.array_equal(info["final_observation"], np.array([f[0] for f in finals]))
    # the returned observation is the next episode's first (the generator continues)
    assert np.array_equal(obs, np.array([e.reset()[0] for e in singles]))


def test_bad_actions_shape():
    v = afenv.VectorEnv(2, "aortic-arch", threads=1, overrides=FAST)
    v.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2, 2\)"):
        v.step(np.zeros((3, 2)))


def test_pickle():
    v = afenv.VectorEnv(2, "aortic-arch", threads=2, seed=4, **KW)
    o1, _ = v.reset()
    v2 = pickle.loads(pickle.dumps(v))
    o2, _ = v2.reset()
    assert np.array_equal(o1, o2)


def test_gil_is_released_during_step():
    # one long batch step (8 envs x 2 s of engine time); a Python thread must run meanwhile
    v = afenv.VectorEnv(8, "aortic-arch", threads=1, control_dt=2.0, overrides=FAST)
    v.reset(seed=0)
    stamps = []
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            stamps.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=ticker)
    t.start()
    time.sleep(0.01)
    t0 = time.perf_counter()
    v.step(np.full((8, 2), [0.05, 0.0]))
    t1 = time.perf_counter()
    stop.set()
    t.join()
    # the calling thread holds the GIL at most a switch interval around the call
    margin = 2 * 0.005 + 0.005
    assert t1 - t0 > 4 * margin, "the step was too short to tell"
    inside = [s for s in stamps if t0 + margin < s < t1 - margin]
    assert inside, f"no Python thread ran during a {t1 - t0:.3f} s step: GIL held"
