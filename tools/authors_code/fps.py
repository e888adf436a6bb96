"""Frames per second of the authors' code: a wall-clock and CPU-time stamp after every
iteration (OnlineStorage.after_update), written as JSON to $STAMPS_OUT.
Usage: HX_DIR=... STAMPS_OUT=out.json python3 fps.py <main.py arguments>"""
import json
import os
import sys
import time

import harness
import torch
from algorithms.online_storage import OnlineStorage

stamps, cpu_stamps = [], []
_after_update = OnlineStorage.after_update


def after_update(self):
    _after_update(self)
    stamps.append(time.time())
    cpu_stamps.append(time.process_time())


OnlineStorage.after_update = after_update
t0 = time.time()
try:
    harness.run_main(sys.argv[1:])
finally:
    t_end = time.time()
    if os.environ.get("STAMPS_OUT"):
        with open(os.environ["STAMPS_OUT"], "w") as f:
            json.dump(dict(t0=t0, t_end=t_end, stamps=stamps, cpu_stamps=cpu_stamps,
                           torch_threads=torch.get_num_threads()), f)
    print(f"[fps] iterations={len(stamps)} wall={t_end - t0:.1f}s", flush=True)
