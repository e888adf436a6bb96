#!/usr/bin/env bash
# Runs a table of hyperx-train runs: one line per run, JOBS at a time on this machine, and on
# many machines as a job array (each array element takes every ARRAY_SIZE-th line).
#
#   tools/sweep.sh [TABLE]          (the table from stdin when no file is given)
#
# A line is `<env> <method> <frames> <seed> [key=value ...]`; `#` starts a comment. Each run
# lives in $ROOT/<env>_<method>[_<key><value>...]_s<seed>/ with its log beside it as .log. A
# finished run (marked by a `finished` file) is skipped, a run with a checkpoint is resumed
# (bit-exactly), any other is started, so the sweep can be rerun at any time: after a crash, a
# reboot, or with more lines. A run that fails or is stopped keeps its checkpoint for the next
# call; the others go on.
#
# Environment:
#   TRAIN        hyperx-train (default ./build/release/examples/hyperx-train)
#   ROOT         where the run folders go (default runs/sweep)
#   JOBS         runs at a time (default: the number of cores)
#   THREADS      --threads of each run (default 1: JOBS runs of one thread use JOBS cores best)
#   PROCESSES    > 1 runs each line as `mpirun -np PROCESSES` (one agent on PROCESSES
#                processes; MPIRUN, default mpirun, with MPIRUN_ARGS)
#   ARRAY_INDEX, ARRAY_SIZE
#                this machine's share of the table: lines i with i % ARRAY_SIZE == ARRAY_INDEX
#                (counting from 0, comments and blank lines not counted). Default: from a
#                SLURM job array (SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_COUNT), else 0 and 1.
#
# Example, two machines of a SLURM array (sbatch --array=0-1 ...), 2 runs at a time each:
#   ROOT=/shared/runs JOBS=2 tools/sweep.sh table.txt
set -euo pipefail

TRAIN=${TRAIN:-./build/release/examples/hyperx-train}
ROOT=${ROOT:-runs/sweep}
JOBS=${JOBS:-$(nproc)}
THREADS=${THREADS:-1}
PROCESSES=${PROCESSES:-1}
MPIRUN=${MPIRUN:-mpirun}
MPIRUN_ARGS=${MPIRUN_ARGS:-}
ARRAY_INDEX=${ARRAY_INDEX:-${SLURM_ARRAY_TASK_ID:-0}}
ARRAY_SIZE=${ARRAY_SIZE:-${SLURM_ARRAY_TASK_COUNT:-1}}

fail() {
  echo "sweep.sh: $*" >&2
  exit 2
}
[[ -x $TRAIN ]] || fail "TRAIN=$TRAIN is not an executable (build hyperx-train first)"
[[ $JOBS =~ ^[1-9][0-9]*$ ]] || fail "JOBS: expected a positive number, got '$JOBS'"
[[ $THREADS =~ ^[1-9][0-9]*$ ]] || fail "THREADS: expected a positive number, got '$THREADS'"
[[ $PROCESSES =~ ^[1-9][0-9]*$ ]] || fail "PROCESSES: expected a positive number, got '$PROCESSES'"
[[ $ARRAY_SIZE =~ ^[1-9][0-9]*$ ]] || fail "ARRAY_SIZE: expected a positive number, got '$ARRAY_SIZE'"
[[ $ARRAY_INDEX =~ ^[0-9]+$ && $ARRAY_INDEX -lt $ARRAY_SIZE ]] ||
  fail "ARRAY_INDEX: expected a number in [0, $ARRAY_SIZE), got '$ARRAY_INDEX'"

# One run: a table line's fields.
one() {
  local env=$1 method=$2 frames=$3 seed=$4
  shift 4
  local name="${env}_${method}" extra=() kv
  for kv in "$@"; do
    name+="_${kv//=/}"
    extra+=(--set "$kv")
  done
  local dir="$ROOT/${name}_s${seed}"
  if [ -f "$dir/finished" ]; then echo "skip $dir (finished)"; return 0; fi
  mkdir -p "$ROOT"
  local launch=("$TRAIN")
  if [ "$PROCESSES" -gt 1 ]; then
    # shellcheck disable=SC2206 # MPIRUN_ARGS is a list of words on purpose
    launch=("$MPIRUN" -np "$PROCESSES" $MPIRUN_ARGS "$TRAIN")
  fi
  local status=0
  if [ -f "$dir/checkpoint/agent.bin" ]; then
    echo "resume $dir"
    "${launch[@]}" --resume "$dir" --threads "$THREADS" >> "$dir.log" 2>&1 || status=$?
  else
    echo "start $dir ($frames frames)"
    "${launch[@]}" --env "$env" --method "$method" --frames "$frames" --seed "$seed" \
      --threads "$THREADS" --out "$dir" "${extra[@]}" --overwrite > "$dir.log" 2>&1 || status=$?
  fi
  # A stopped or failed run keeps its checkpoint and is resumed by the next call.
  if [ "$status" -ne 0 ]; then echo "stopped $dir (exit $status; see $dir.log)"; return 0; fi
  touch "$dir/finished"
  echo "done $dir: $(grep 'frames/s' "$dir.log" | tail -1)"
}
export -f one
export TRAIN ROOT THREADS PROCESSES MPIRUN MPIRUN_ARGS

# This machine's lines of the table, checked, one per line for xargs.
share() {
  local i=0 line fields
  while IFS= read -r line || [ -n "$line" ]; do
    line=${line%%#*}
    read -r -a fields <<<"$line" || true
    [ ${#fields[@]} -eq 0 ] && continue
    [ ${#fields[@]} -ge 4 ] || fail "bad line '$line': expected <env> <method> <frames> <seed> [key=value ...]"
    if [ $((i % ARRAY_SIZE)) -eq "$ARRAY_INDEX" ]; then echo "${fields[*]}"; fi
    i=$((i + 1))
  done
}

if [ $# -gt 0 ]; then
  [[ -f $1 ]] || fail "no table file '$1'"
  exec <"$1"
fi
lines=$(share)  # the whole table is checked before any run starts
[ -n "$lines" ] || { echo "sweep.sh: no line of the table for array element $ARRAY_INDEX of $ARRAY_SIZE"; exit 0; }
printf '%s\n' "$lines" | xargs -P "$JOBS" -L 1 bash -c 'one "$@"' _
