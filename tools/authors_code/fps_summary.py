"""Frames per second from an fps.py stamps file: skips WARMUP iterations and times the rest,
by wall clock and per CPU-second of the authors' main process.
Usage: python3 fps_summary.py stamps.json [WARMUP=5] [FRAMES_PER_ITERATION=2400]"""
import json
import sys

path = sys.argv[1]
warmup = int(sys.argv[2]) if len(sys.argv) > 2 else 5
frames_per_iteration = int(sys.argv[3]) if len(sys.argv) > 3 else 2400  # 16 processes x 150 steps
with open(path) as f:
    d = json.load(f)
wall, cpu = d["stamps"], d["cpu_stamps"]
timed = len(wall) - 1 - warmup
if timed < 1:
    sys.exit(f"{path}: {len(wall)} iterations recorded, none left after {warmup} of warm-up")
print(f"iterations recorded {len(wall)}, timed {timed} (after {warmup} of warm-up), "
      f"torch threads {d['torch_threads']}")
print(f"frames/s wall {frames_per_iteration * timed / (wall[-1] - wall[warmup]):.0f}, "
      f"per main-process CPU-second {frames_per_iteration * timed / (cpu[-1] - cpu[warmup]):.0f}")
