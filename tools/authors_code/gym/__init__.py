"""Minimal stand-in for the gym 0.17 API used by lmzintgraf/hyperx (benchmarking only)."""
import numpy as np

if "bool" not in np.__dict__:  # numpy >= 1.24 removed the alias the reference code uses
    np.bool = bool

from gym import logger, spaces  # noqa: E402
from gym.core import Env, Wrapper  # noqa: E402
from gym.envs.registration import make, register  # noqa: E402

__version__ = "0.17.shim"
from gym import wrappers  # noqa: E402,F401
