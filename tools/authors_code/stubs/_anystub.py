"""Import-only stand-in for plotting libraries (plots are never drawn in these benchmark runs)."""
class _Any:
    def __init__(self, *a, **k): pass
    def __call__(self, *a, **k): return _Any()
    def __getattr__(self, name):
        if name.startswith('__'): raise AttributeError(name)
        return _Any()
