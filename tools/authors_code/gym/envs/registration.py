import importlib

registry = {}


def load(name):
    mod_name, attr_name = name.split(":")
    return getattr(importlib.import_module(mod_name), attr_name)


class EnvSpec:
    def __init__(self, id, entry_point=None, max_episode_steps=None, kwargs=None, **_):
        self.id = id
        self.entry_point = entry_point
        self.max_episode_steps = max_episode_steps
        self._kwargs = dict(kwargs or {})

    def make(self, **kwargs):
        kw = {**self._kwargs, **kwargs}
        ep = self.entry_point
        cls = load(ep) if isinstance(ep, str) else ep
        env = cls(**kw)
        env.spec = self
        return env


def register(id, **kwargs):
    registry[id] = EnvSpec(id, **kwargs)


def spec(id):
    return registry[id]


def make(id, **kwargs):
    # gym 0.17.2: wrap in TimeLimit when the spec has max_episode_steps
    env = registry[id].make(**kwargs)
    if env.spec is not None and env.spec.max_episode_steps is not None:
        from gym.wrappers.time_limit import TimeLimit
        env = TimeLimit(env, max_episode_steps=env.spec.max_episode_steps)
    return env
