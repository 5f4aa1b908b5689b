"""Kessler: multi-debris rendezvous planning with refuelling and collision avoidance.

Units: km, s, km/s and radians throughout.
"""
import sys as _sys

from . import _core
from ._core import (OBSERVATION_VERSION, ConfigError, Env, TransferPlan, VectorEnv, astro,
                    config_toml, presets, tle)

_sys.modules[__name__ + ".astro"] = astro
_sys.modules[__name__ + ".tle"] = tle

__all__ = ["astro", "tle", "Env", "VectorEnv", "TransferPlan", "ConfigError", "config_toml",
           "presets", "OBSERVATION_VERSION"]
