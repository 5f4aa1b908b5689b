"""Gymnasium wrapper of kessler.Env.

``KesslerEnv`` is a ``gymnasium.Env`` (Box observations, Discrete actions, ``action_masks()`` as
sb3-contrib's MaskablePPO expects) when gymnasium is importable; the rest of this module imports
without it. Train with sb3-contrib::

    from sb3_contrib import MaskablePPO
    from kessler.gym import KesslerEnv
    model = MaskablePPO("MlpPolicy", KesslerEnv(seed=0), learning_rate=5e-6, n_steps=2048,
                        gamma=0.99, clip_range=0.2, policy_kwargs=dict(net_arch=[256, 256]))
    model.learn(10_000_000)
"""
import numpy as np

import kessler

try:  # pragma: no cover - depends on the installation
    import gymnasium as _gym
    from gymnasium import spaces as _spaces
    HAVE_GYMNASIUM = True
except ImportError:  # gymnasium is not a Debian package
    _gym = None
    _spaces = None
    HAVE_GYMNASIUM = False


class _Box:
    """Minimal stand-in for gymnasium.spaces.Box (shape, dtype, low, high)."""

    def __init__(self, low, high, shape, dtype):
        self.low = np.full(shape, low, dtype=dtype)
        self.high = np.full(shape, high, dtype=dtype)
        self.shape = tuple(shape)
        self.dtype = np.dtype(dtype)

    def contains(self, x):
        x = np.asarray(x)
        return x.shape == self.shape and bool(np.all(x >= self.low) and np.all(x <= self.high))


class _Discrete:
    """Minimal stand-in for gymnasium.spaces.Discrete."""

    def __init__(self, n):
        self.n = int(n)
        self.shape = ()
        self.dtype = np.dtype(np.int64)

    def contains(self, a):
        return 0 <= int(a) < self.n


_Base = _gym.Env if HAVE_GYMNASIUM else object


class KesslerEnv(_Base):
    """The Kessler decision process behind Gymnasium's API."""

    metadata = {"render_modes": ["ansi"]}

    def __init__(self, preset="paper", seed=0, config=None):
        self._env = kessler.Env(config=config, preset=preset, seed=seed)
        n_obs, n_act = self._env.obs_size, self._env.n_actions
        # Observation entries are scaled to [-1.5, 1.5] at most (docs/observation.md).
        if HAVE_GYMNASIUM:
            self.observation_space = _spaces.Box(-1.5, 1.5, (n_obs,), np.float32)
            self.action_space = _spaces.Discrete(n_act)
        else:
            self.observation_space = _Box(-1.5, 1.5, (n_obs,), np.float32)
            self.action_space = _Discrete(n_act)
        self._seed = seed

    def reset(self, *, seed=None, options=None):
        if HAVE_GYMNASIUM:
            super().reset(seed=seed)
        return self._env.reset(seed=seed, options=options)

    def step(self, action):
        return self._env.step(int(action))

    def action_masks(self):
        return self._env.action_masks()

    def render(self):
        return self._env.mission_string()

    @property
    def unwrapped_env(self):
        return self._env
