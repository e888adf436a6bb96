"""What the PyTorch fixture scripts (tools/make_*fixture*.py) share: torch's deterministic
float32 setup, the exact float32 JSON text of the fixtures under tests/data/, writing them,
the float32-vs-float64 agreement measure and the search for a usable seed.

Every number is a float32 value written with the fewest digits that parse back (as a double,
then rounded to float) to exactly that value; see number().
"""

import json
import math
import struct
from pathlib import Path

import torch

DATA_DIR = Path(__file__).resolve().parent.parent / "tests" / "data"


def deterministic_torch():
    """float32 by default, deterministic algorithms, one thread (a fixed reduction order)."""
    torch.set_default_dtype(torch.float32)
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(1)


# ---- JSON output -------------------------------------------------------------------------

def to_f32(x):
    """x rounded to float32 as C++'s static_cast<float>(double) does."""
    return struct.unpack("f", struct.pack("f", x))[0]


def number(x):
    """The shortest decimal that parses (as a double, then cast to float) back to float32 x.

    Doubles that are not float32 values (hyper-parameters such as lr) are written exactly.
    """
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise TypeError(f"not a number: {x!r}")
    if isinstance(x, int):
        return str(x)
    assert math.isfinite(x), f"{x!r} is not finite"
    if to_f32(x) != x:
        return repr(x)
    for digits in range(6, 10):
        s = "%.*g" % (digits, x)
        if to_f32(float(s)) == x:
            return s
    return repr(x)  # exact as a double, so exact as a float


def plain(value):
    """Tensors to nested lists; dicts and lists recursively."""
    if isinstance(value, torch.Tensor):
        assert value.dtype in (torch.float32, torch.int64), value.dtype
        return value.detach().tolist()
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def dump(value, indent=0):
    """Compact but readable JSON: one line per innermost list, one line per dict key."""
    pad = "  " * indent
    if isinstance(value, dict):
        items = [f"{pad}  {json.dumps(k)}: {dump(v, indent + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(value, list):
        if all(not isinstance(v, (list, dict)) for v in value):
            return "[" + ", ".join(dump(v) for v in value) + "]"
        inner = ",\n".join(pad + "  " + dump(v, indent + 1) for v in value)
        return "[\n" + inner + "\n" + pad + "]"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    return number(value)


def write_fixture(name, layout, fixture):
    """tests/data/<name>: {"layout": layout, **fixture} as exact float32 text."""
    text = dump(plain({"layout": layout, **fixture})) + "\n"
    json.loads(text)  # must be valid JSON
    DATA_DIR.mkdir(parents=True, exist_ok=True)
    path = DATA_DIR / name
    path.write_text(text)
    print(f"wrote {path.relative_to(DATA_DIR.parent.parent)} ({len(text)} bytes)")


# ---- checks ------------------------------------------------------------------------------

def scaled_error(a, b):
    """max |a - b| / max(1, |b|), in float64: the tests' tolerance measure."""
    return ((a.double() - b.double()).abs() / b.double().abs().clamp(min=1.0)).max().item()


def first_seed(make, index, failure):
    """make(seed) for the seeds 100 (index + 1) to 100 (index + 1) + 49 in turn: the first
    result that is not None (make rejects a seed by returning None); RuntimeError(failure) if
    every seed is rejected."""
    for seed in range(100 * (index + 1), 100 * (index + 1) + 50):
        case = make(seed)
        if case is not None:
            return case
    raise RuntimeError(failure)
