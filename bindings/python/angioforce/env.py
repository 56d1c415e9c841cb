"""Gymnasium-style navigation environments on angioforce (docs/embedding.md, "Python").

NavigationEnv: one simulation; the task is to bring the instrument tip from the access point to
a target branch of a scenario's vessel tree (by default the brachiocephalic trunk of the built-in
`aortic-arch`). Action: (insertion speed [m/s], rotation speed [rad/s]), held for `control_dt`.
Reward: progress along the centerline path to the target (`progress_reward` per metre), minus
`force_penalty` per newton of peak wall force (f_collision) above `safe_force`, plus
`success_reward` when the tip is within `target_tolerance` of the target point. `info` carries
the forces of the last step.

VectorEnv: K such environments stepped together in C++ threads with the GIL released; episodes
that end are reset in the same step (gymnasium's vector convention, the last observation in
info["final_observation"]).

Both are constructible from a scenario (built-in name or JSON path) and a seed, and picklable
(a pickle holds the settings, not the episode), so Ray/RLlib workers or Slurm array tasks can
build their own copies.
"""

import os

import numpy as np

from . import _core
from .spaces import HAVE_GYMNASIUM, Box

if HAVE_GYMNASIUM:  # pragma: no cover - depends on the machine
    import gymnasium

    _EnvBase = gymnasium.Env
else:

    class _EnvBase:
        """Stand-in for gymnasium.Env (reset/step/render/close, metadata, np_random)."""

        metadata = {"render_modes": []}
        render_mode = None
        spec = None
        _np_random = None

        @property
        def np_random(self):
            if self._np_random is None:
                self._np_random = np.random.default_rng()
            return self._np_random

        def reset(self, *, seed=None, options=None):
            if seed is not None:
                self._np_random = np.random.default_rng(seed)

        def render(self):
            return None

        def close(self):
            pass

        @property
        def unwrapped(self):
            return self


#: observation entries, in order (units in docs/embedding.md)
OBSERVATION_NAMES = (
    "tip_x", "tip_y", "tip_z",                  # [m] tip relative to the access point
    "dir_x", "dir_y", "dir_z",                  # unit direction of the last segment
    "to_target_x", "to_target_y", "to_target_z",  # [m] target point minus tip
    "insertion",                                # [m]
    "rotation",                                 # [rad]
    "path_distance",                            # [m] along the centerline to the target
    "f_collision",                              # [N] wall force
    "f_proximal",                               # [N] axial reaction at the driven end
    "torque_proximal",                          # [N m]
)

# the settings and their defaults come from the C++ task (NavConfig)
_DEFAULTS = _core._nav_defaults()


def _config(kwargs):
    unknown = sorted(set(kwargs) - set(_DEFAULTS))
    if unknown:
        raise TypeError(
            "unknown environment setting(s): " + ", ".join(unknown)
            + "; known: " + ", ".join(sorted(_DEFAULTS))
        )
    cfg = dict(_DEFAULTS)
    cfg.update(kwargs)
    return cfg


def _scenario_arg(scenario):
    # a path stays a path (str), a built-in name stays a name
    return os.fspath(scenario)


def _fresh_seed():
    return int(np.random.SeedSequence().entropy % (2**63))


def _action_space(cfg, shape=(2,)):
    hi = np.array([cfg["max_insertion_speed"], cfg["max_rotation_speed"]])
    return Box(np.broadcast_to(-hi, shape), np.broadcast_to(hi, shape), dtype=np.float64)


class NavigationEnv(_EnvBase):
    """NavigationEnv(scenario="aortic-arch", overrides=None, seed=None, **settings).

    settings (SI units; defaults in parentheses): target_branch ("brachiocephalic-trunk"),
    target_depth (0.02 m), target_tolerance (0.005 m), control_dt (0.012 s), max_insertion_speed
    (0.05 m/s), max_rotation_speed (pi rad/s), start_insertion (0 m; the rod is fed there
    once at construction), start_insertion_jitter (0 m), start_rotation_jitter (0 rad),
    safe_force (1 N), progress_reward (100 per m), force_penalty (1 per N), success_reward (10),
    max_episode_steps (2000).
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario="aortic-arch", overrides=None, seed=None, render_mode=None,
                 **settings):
        if render_mode is not None:
            raise ValueError(f"render_mode {render_mode!r} is not supported (use env.nodes)")
        self.render_mode = None
        self._args = dict(scenario=_scenario_arg(scenario), overrides=dict(overrides or {}),
                          seed=seed, **settings)
        self._cfg = _config(settings)
        self._task = _core._NavTask(self._args["scenario"], self._args["overrides"], self._cfg)
        self._seed = seed
        self._seeded = False
        lo, hi = self._task.bounds()
        self.observation_space = Box(lo, hi, dtype=np.float64)
        self.action_space = _action_space(self._cfg)

    # gymnasium API ------------------------------------------------------------------------
    def reset(self, *, seed=None, options=None):
        if options:
            raise ValueError(f"reset: unknown options {sorted(options)} (none are defined)")
        if seed is None and not self._seeded:
            seed = self._seed if self._seed is not None else _fresh_seed()
        super().reset(seed=seed)
        if seed is not None:
            self.action_space.seed(seed)
        self._seeded = True
        self._task.reset(-1 if seed is None else int(seed))
        return self._task.observe(), self._task.info()

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,):
            raise ValueError(f"step: action must have shape (2,), got {a.shape}")
        reward, terminated, truncated = self._task.step(float(a[0]), float(a[1]))
        return self._task.observe(), reward, terminated, truncated, self._task.info()

    def render(self):
        return None

    def close(self):
        pass

    # extras -------------------------------------------------------------------------------
    @property
    def nodes(self):
        """Node positions [m], an (n, 3) read-only view (no copy)."""
        return self._task.nodes

    @property
    def report(self):
        """The last engine step's report (a dict keyed by angioforce.TRACE_COLUMNS)."""
        return self._task.report

    @property
    def settings(self):
        """The task settings in force (after defaults)."""
        return self._task.config()

    def path_distance(self, branch, arc_length):
        """Path distance [m] from (branch index, arc length [m]) to the target point."""
        return self._task.path_distance(int(branch), float(arc_length))

    def __reduce__(self):
        # a pickle holds how to build the env (scenario, overrides, seed, settings)
        return (_make_navigation_env, (self._args,))


def _make_navigation_env(args):
    return NavigationEnv(**args)


class VectorEnv:
    """VectorEnv(num_envs, scenario="aortic-arch", overrides=None, threads=None, seed=None,
    **settings): num_envs NavigationEnv tasks stepped together by `threads` C++ threads (default:
    the CPUs this process may use, at most num_envs), the GIL released while they run.

    reset(seed=None, options=None) -> (obs (K, 15), info); env i is seeded with seed + i.
    step(actions (K, 2)) -> (obs, reward (K,), terminated (K,), truncated (K,), info): info maps
    each name of angioforce.INFO_NAMES to a (K,) array, and "final_observation" (K, 15) /
    "_final_observation" (K,) give the last observation of episodes that ended in this step
    (those envs are already reset; obs holds their first observation).
    """

    metadata = {"render_modes": [], "autoreset_mode": "same-step"}

    def __init__(self, num_envs, scenario="aortic-arch", overrides=None, threads=None, seed=None,
                 **settings):
        if threads is None:
            try:
                threads = len(os.sched_getaffinity(0))
            except AttributeError:  # pragma: no cover - not Linux
                threads = os.cpu_count() or 1
            threads = max(1, min(int(threads), int(num_envs)))
        self._args = dict(num_envs=num_envs, scenario=_scenario_arg(scenario),
                          overrides=dict(overrides or {}), threads=threads, seed=seed, **settings)
        self._cfg = _config(settings)
        self._batch = _core._NavBatch(self._args["scenario"], self._args["overrides"], self._cfg,
                                      int(num_envs), int(threads))
        self.num_envs = int(num_envs)
        self.threads = self._batch.threads
        self._seed = seed
        self._seeded = False
        lo, hi = self._batch.bounds()
        self.single_observation_space = Box(lo, hi, dtype=np.float64)
        self.single_action_space = _action_space(self._cfg)
        k = self.num_envs
        self.observation_space = Box(np.broadcast_to(lo, (k, lo.size)),
                                     np.broadcast_to(hi, (k, hi.size)), dtype=np.float64)
        self.action_space = _action_space(self._cfg, (k, 2))

    def reset(self, *, seed=None, options=None):
        if options:
            raise ValueError(f"reset: unknown options {sorted(options)} (none are defined)")
        if seed is None and not self._seeded:
            seed = self._seed if self._seed is not None else _fresh_seed() % (2**62)
        if seed is not None:
            self.action_space.seed(seed)
        self._seeded = True
        obs = self._batch.reset(-1 if seed is None else int(seed))
        return obs, {}

    def step(self, actions):
        obs, reward, terminated, truncated, info, final_obs = self._batch.step(actions)
        infos = {name: info[:, i] for i, name in enumerate(_core.INFO_NAMES)}
        done = terminated | truncated
        infos["final_observation"] = final_obs
        infos["_final_observation"] = done
        return obs, reward, terminated, truncated, infos

    def close(self):
        pass

    def __reduce__(self):
        return (_make_vector_env, (self._args,))


def _make_vector_env(args):
    return VectorEnv(**args)


def make_env(scenario="aortic-arch", seed=None, **settings):
    """A NavigationEnv from a scenario path or name and a seed: the factory to hand a worker
    (Ray/RLlib `register_env`, one Slurm array task)."""
    return NavigationEnv(scenario, seed=seed, **settings)
