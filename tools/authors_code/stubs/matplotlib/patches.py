import sys as _sys
sys_path_hack = None
from _anystub import _Any as _A
def __getattr__(name):
    if name.startswith('__'): raise AttributeError(name)
    return _A()
