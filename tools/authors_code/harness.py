"""Common set-up for running the authors' unmodified main.py (lmzintgraf/hyperx) on this
machine: one torch thread, numpy's removed `np.bool` alias, a no-op SummaryWriter
(tensorboard is not installed) and no plotting (matplotlib is not installed)."""
import os
import runpy
import sys
import types

HX = os.environ["HX_DIR"]  # a checkout of github.com/lmzintgraf/hyperx
sys.path.insert(0, HX)

import numpy as np  # noqa: E402

if "bool" not in np.__dict__:
    np.bool = bool

import torch  # noqa: E402

torch.set_num_threads(1)


class _SummaryWriter:
    def __init__(self, *a, **k):
        pass

    def __getattr__(self, name):
        return lambda *a, **k: None


_tb = types.ModuleType("torch.utils.tensorboard")
_tb.SummaryWriter = _SummaryWriter
sys.modules["torch.utils.tensorboard"] = _tb
torch.utils.tensorboard = _tb

os.chdir(HX)
import utils.evaluation as _evaluation  # noqa: E402

_evaluation.visualise_behaviour = lambda *a, **k: None


def run_main(argv):
    """Runs main.py with the given arguments, as `python main.py argv...` would."""
    sys.argv = ["main.py"] + list(argv)
    runpy.run_path(os.path.join(HX, "main.py"), run_name="__main__")
