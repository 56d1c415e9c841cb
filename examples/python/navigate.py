#!/usr/bin/env python3
"""Drives angioforce.env.NavigationEnv with a random or a scripted agent and prints what the
episode did (docs/embedding.md, "Python").

    PYTHONPATH=build/python /usr/bin/python3 examples/python/navigate.py --agent scripted

The scripted agent pushes at full speed while the path distance to the target falls, and pulls
back while turning the wire when it stops falling (the tip went the wrong way or is stuck) or the
wall force passes twice the safe limit. The random agent samples the action space.
"""

import argparse

import numpy as np

from angioforce.env import NavigationEnv


def scripted(env):
    """A policy closure: obs, info -> action."""
    v_max, w_max = env.action_space.high
    state = {"history": [], "backing": 0}

    def act(obs, info):
        d = info["path_distance"]
        hist = state["history"]
        if state["backing"] > 0:
            state["backing"] -= 1
            if state["backing"] == 0:
                hist.clear()
            return np.array([-v_max, w_max])
        hist.append(d)
        # less than 2 mm of progress over the last 40 steps (0.48 s), or a hard push: back off
        stuck = len(hist) > 40 and hist[-41] - d < 0.002
        if stuck or info["peak_wall_force"] > 2.0 * env.settings["safe_force"]:
            state["backing"] = 8
        return np.array([v_max, 0.0])

    return act


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--agent", choices=["random", "scripted"], default="scripted")
    p.add_argument("--scenario", default="aortic-arch", help="built-in name or scenario.json")
    # the presets are straight wires: pushed, the tip takes the first arch branch it meets
    p.add_argument("--target", default="left-subclavian", help="target branch name")
    p.add_argument("--nodes", type=int, default=100, help="instrument nodes")
    p.add_argument("--steps", type=int, default=1500, help="max env steps (12 ms each)")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()

    env = NavigationEnv(a.scenario, {"instrument.n_nodes": a.nodes}, seed=a.seed,
                        target_branch=a.target, max_episode_steps=a.steps,
                        start_rotation_jitter=np.pi)
    policy = scripted(env) if a.agent == "scripted" else (lambda obs, info:
                                                         env.action_space.sample())
    obs, info = env.reset()
    d0 = info["path_distance"]
    total, peak, n = 0.0, 0.0, 0
    terminated = truncated = False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(policy(obs, info))
        total += reward
        peak = max(peak, info["peak_wall_force"])
        n += 1
        if n % 250 == 0:
            print(f"step {n:5d}  t = {n * env.settings['control_dt']:6.2f} s  insertion "
                  f"{obs[9] * 100:5.1f} cm  path to target {info['path_distance'] * 100:5.1f} cm"
                  f"  tip in {info['tip_branch']}")
    print(f"{a.agent} agent: {n} steps, return {total:.2f}, path to target "
          f"{d0 * 100:.1f} -> {info['path_distance'] * 100:.1f} cm, "
          f"{'reached' if info['success'] else 'did not reach'} {a.target}, "
          f"peak wall force {peak:.3f} N")


if __name__ == "__main__":
    main()
