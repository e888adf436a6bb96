#!/usr/bin/env bash
# Tests of the hyperx-train, hyperx-eval and hyperx-results programs (registered with CTest by
# examples/CMakeLists.txt).
#
#   cli_tests.sh <hyperx-train> <hyperx-eval> <scratch dir>
#                kill_resume|extend_keep|tensorboard|baselines|bad_input|crash_safety|every_method|list|results|
#                mujoco|mpi|sweep
#                <hyperx-results>
#                [mpirun]
set -euo pipefail

TRAIN=$1
EVAL=$2
WORK=$3
CASE=$4
RESULTS=${5:-}
MPIRUN=${6:-}

fail() {
  echo "FAIL: $*" >&2
  exit 1
}

# The string value of a top-level key of a config.json as hyperx-train writes it (one key a line).
json_string() {
  sed -n "s/^  \"$1\": \"\\([^\"]*\\)\",*\$/\\1/p" "$2"
}

# A Treasure Mountain run of a few seconds: the preset's structure at test sizes, 40
# iterations of 200 frames, an evaluation every 2 and a checkpoint every 4.
TINY=(num_processes=4 policy_num_steps=50 eval_interval=2 save_interval=4 eval_tasks=3
  policy_layers=[16] latent_dim=3 encoder_gru_hidden_size=16 reward_decoder_layers=[16]
  state_decoder_layers=[16] layers_rpf_prior=[16] layers_rpf_predictor=[16] rpf_output_dim=8
  rpf_batch_size=16 vae_batch_num_trajs=4 size_vae_buffer=20 ppo_num_minibatch=2
  precollect_len=0)
FRAMES=8000

# The same configuration as a JSON file for --config (numbers, arrays, a string, a null).
write_tiny_json() {
  cat >"$1" <<'EOF'
{"num_processes": 4, "policy_num_steps": 50, "eval_interval": 2, "save_interval": 4,
 "eval_tasks": 3, "policy_layers": [16], "latent_dim": 3, "encoder_gru_hidden_size": 16,
 "reward_decoder_layers": [16], "state_decoder_layers": [16], "layers_rpf_prior": [16],
 "layers_rpf_predictor": [16], "rpf_output_dim": 8, "rpf_batch_size": 16,
 "vae_batch_num_trajs": 4, "size_vae_buffer": 20, "ppo_num_minibatch": 2, "precollect_len": 0,
 "task_pred_type": "task_id", "tbptt_stepsize": null, "decode_state": true}
EOF
}

# metrics.csv without its wall-time column (the 3rd), the one that depends on the machine.
without_wall_time() { cut -d, -f3 --complement "$1"; }

# Data rows of a metrics.csv (0 if it does not exist yet).
rows() { if [[ -f $1 ]]; then echo $(($(wc -l <"$1") - 1)); else echo 0; fi; }

# expect_error <status> <regex> <command...>: the command exits with <status> and prints a
# line matching <regex>.
expect_error() {
  local want=$1 regex=$2
  shift 2
  local out status=0
  out=$("$@" 2>&1) || status=$?
  [[ $status == "$want" ]] || fail "'$*' exited with $status, expected $want; it printed: $out"
  grep -Eq -- "$regex" <<<"$out" || fail "'$*' printed '$out', expected it to match '$regex'"
  echo "ok: '$*' -> $status: $out"
}

# stop_at_first_row <run dir> <log> <command...>: runs the training command in the background,
# stops it with SIGTERM once metrics.csv has a row (it saves a checkpoint and exits with
# 128 + 15) and checks that it did.
stop_at_first_row() {
  local dir=$1 log=$2
  shift 2
  "$@" >"$log" &
  local pid=$! status=0
  for _ in $(seq 4000); do
    [[ $(rows "$dir/metrics.csv") -ge 1 ]] && break
    sleep 0.005
  done
  kill -TERM $pid 2>/dev/null || fail "'$*' ended before it could be stopped"
  wait $pid || status=$?
  [[ $status == 143 ]] || fail "'$*' exited with $status, expected 143: $(cat "$log")"
}

case $CASE in
tensorboard)
  # --tensorboard: the event files read back by an independent reader (tools/read_tfevents.py:
  # its own CRC-32C and protobuf decoding), against metrics.csv and iterations.jsonl.
  command -v python3 >/dev/null || { echo "no python3: skipped"; exit 77; }
  READER=$(cd "$(dirname "$0")/../.." && pwd)/tools/read_tfevents.py
  T=$WORK/T
  rm -rf "$T"
  mkdir -p "$WORK"
  "$TRAIN" --frames 2000 --seed 4 --set "${TINY[@]}" --tensorboard --out "$T" >"$WORK/T1.log"
  grep -q '"tensorboard": true' "$T/config.json" || fail "config.json does not record --tensorboard"
  files=("$T"/tensorboard/events.out.tfevents.*)
  [[ ${#files[@]} == 1 && -s ${files[0]} ]] || fail "expected one event file, got: ${files[*]}"
  python3 "$READER" "${files[0]}" >"$WORK/T.scalars" || fail "the event file does not read back"
  grep -q "^file_version brain.Event:2$" "$WORK/T.scalars" || fail "no file_version event"
  [[ $(grep -c "^frames " "$WORK/T.scalars") == 10 ]] || fail "expected 10 iterations of scalars"
  [[ $(grep -c "^frames " "$WORK/T.scalars") == $(wc -l <"$T/iterations.jsonl") ]] ||
    fail "one event per line of iterations.jsonl"
  # Every evaluation's returns, per iteration and per frame, as metrics.csv has them.
  python3 - "$T/metrics.csv" "$WORK/T.scalars" <<'PY' || fail "the event file and metrics.csv disagree"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
got = {}
for line in open(sys.argv[2]):
    tag, step, value = line.split()[:3] if len(line.split()) == 3 else (None, None, None)
    if tag:
        got[(tag, int(step))] = float(value)
assert len(rows) == 5, len(rows)
for r in rows:
    it, frames = int(r["iteration"]), int(float(r["frames"]))
    for key, tag in [("return_ep1", "return_avg_per_iter/episode_1"),
                     ("return_ci95_ep1", "return_ci95_per_iter/episode_1"),
                     ("meta_return", "return_avg_per_iter/meta_episode"),
                     ("ppo_value_loss", "policy_losses/value_loss"),
                     ("vae_kl", "vae_losses/kl"), ("rnd_loss", "rnd/loss"),
                     ("bonus_total", "bonus/total")]:
        if r[key] == "":
            continue  # not a number this iteration: the event leaves it out too
        want = float(r[key])
        have = got[(tag, it)]
        assert abs(have - want) <= 1e-6 * max(1.0, abs(want)), (tag, it, have, want)
    assert abs(got[("return_avg_per_frame/episode_1", frames)] - float(r["return_ep1"])) <= 1e-6 * max(1.0, abs(float(r["return_ep1"])))
print("ok:", len(rows), "evaluations and", len(got), "scalars agree")
PY
  # A flipped byte is found by the CRCs.
  cp "${files[0]}" "$WORK/T.bad"
  printf '\xff' | dd of="$WORK/T.bad" bs=1 seek=40 conv=notrunc 2>/dev/null
  expect_error 1 "bad (length|data) CRC" python3 "$READER" "$WORK/T.bad"
  # Stopped and resumed without the flag: the run keeps writing, into a new file that begins
  # with a SessionLog START at the resumed iteration.
  U=$WORK/U
  rm -rf "$U"
  stop_at_first_row "$U" "$WORK/U1.log" "$TRAIN" --frames 2000 --seed 4 --set "${TINY[@]}" \
    --tensorboard --out "$U"
  "$TRAIN" --resume "$U" >"$WORK/U2.log"
  files=("$U"/tensorboard/events.out.tfevents.*)
  [[ ${#files[@]} == 2 ]] || fail "expected a second event file after the resume: ${files[*]}"
  resumed_at=$(python3 "$READER" "${files[@]}" | grep "^session_start " | cut -d' ' -f2)
  [[ -n $resumed_at && $resumed_at -gt 0 ]] || fail "no session_start in the resumed file"
  echo "ok: event files read back, agree with metrics.csv, and a resume starts a new session at $resumed_at"
  ;;
extend_keep)
  # A finished run extended with --resume --frames, keeping its last 2 checkpoints and the best.
  E=$WORK/E
  rm -rf "$E"
  mkdir -p "$WORK"
  "$TRAIN" --frames 4000 --seed 2 --set "${TINY[@]}" --out "$E" >"$WORK/E1.log"
  grep -q "^done: 4000 frames" "$WORK/E1.log" || fail "run E did not finish: $(cat "$WORK/E1.log")"
  grep -q '"keep": 0' "$E/config.json" || fail "config.json does not record --keep"
  rows_before=$(rows "$E/metrics.csv")
  cp "$E/config.json" "$WORK/E.config.before"
  expect_error 2 "must exceed the 4000 frames trained" "$TRAIN" --resume "$E" --frames 4000
  expect_error 2 "must exceed the 4000 frames trained" "$TRAIN" --resume "$E" --frames 2000
  expect_error 2 "num_frames: expected a value in" "$TRAIN" --resume "$E" --frames 1e300
  expect_error 2 "--keep: .*expected a count >= 0" "$TRAIN" --resume "$E" --keep -1
  "$TRAIN" --resume "$E" --frames 8000 --keep 2 >"$WORK/E2.log"
  grep -q "extended from 4000 to 8000 frames" "$WORK/E2.log" || fail "no extension line: $(cat "$WORK/E2.log")"
  grep -q "^done: 8000 frames" "$WORK/E2.log" || fail "the extended run did not finish: $(cat "$WORK/E2.log")"
  grep -q '"num_frames": 8000' "$E/config.json" || fail "config.json does not record the new length"
  grep -q '"extended"' "$E/config.json" || fail "config.json does not record the extension"
  [[ $(rows "$E/metrics.csv") -gt $rows_before ]] || fail "the extended run wrote no metrics rows"
  # The last 2 checkpoints (save_interval 4: iterations 36 and 40 of 200 frames) and the best.
  kept=$(cd "$E/checkpoint" && ls -d iteration_* best | sort | tr '\n' ' ')
  [[ $kept == "best iteration_36 iteration_40 " ]] || fail "kept checkpoints: '$kept'"
  [[ -s $E/checkpoint/best/evaluation.txt ]] || fail "best/evaluation.txt is missing"
  grep -q "^meta_return " "$E/checkpoint/best/evaluation.txt" || fail "best/evaluation.txt has no return"
  "$EVAL" --run "$E" --tasks 2 | grep -q "checkpoint at iteration 40, 8000 frames" ||
    fail "hyperx-eval does not see the extended run"
  # An extension interrupted after its checkpoint but before config.json: the checkpoint's
  # configuration wins, so the run extends on from where it is.
  cp "$WORK/E.config.before" "$E/config.json"
  "$TRAIN" --resume "$E" --frames 8400 >"$WORK/E3.log"
  grep -q "extended from 8000 to 8400 frames" "$WORK/E3.log" || fail "no second extension: $(cat "$WORK/E3.log")"
  grep -q "^done: 8400 frames" "$WORK/E3.log" || fail "the second extension did not finish"
  echo "ok: a finished run extends twice and keeps its last checkpoints and its best"
  ;;
kill_resume)
  A=$WORK/A
  B=$WORK/B
  rm -rf "$A" "$B"
  mkdir -p "$WORK"
  write_tiny_json "$WORK/tiny.json"

  # A: uninterrupted, configured from the JSON file. A and B run Eigen's products
  # (HYPERX_REGISTER_KERNEL=none); B resumes without the variable and must take them again from
  # its config.json, or its metrics would differ from A's on a CPU with a register kernel.
  HYPERX_REGISTER_KERNEL=none "$TRAIN" --env treasure_mountain --method hyperx --frames $FRAMES \
    --seed 3 --config "$WORK/tiny.json" --out "$A" >"$WORK/A.log"
  grep -q "^done: $FRAMES frames" "$WORK/A.log" || fail "run A did not finish: $(cat "$WORK/A.log")"

  # B: the same run configured with --set, SIGKILLed once it has a checkpoint and a metrics row
  # past it, then resumed.
  HYPERX_REGISTER_KERNEL=none "$TRAIN" --env treasure_mountain --method hyperx --frames $FRAMES \
    --seed 3 --set "${TINY[@]}" --out "$B" >"$WORK/B1.log" &
  pid=$!
  at_checkpoint=-1
  for _ in $(seq 2000); do
    if [[ $at_checkpoint -lt 0 && -f $B/checkpoint/agent.bin ]]; then
      at_checkpoint=$(rows "$B/metrics.csv")
    fi
    if [[ $at_checkpoint -ge 0 && $(rows "$B/metrics.csv") -gt $at_checkpoint ]]; then break; fi
    sleep 0.005
  done
  kill -KILL $pid 2>/dev/null || fail "run B ended before it could be killed"
  status=0
  { wait $pid; } 2>/dev/null || status=$?
  [[ $status == 137 ]] || fail "run B exited with $status, expected 137 (SIGKILL)"
  killed_at=$(tail -n1 "$B/metrics.csv" | cut -d, -f1)
  echo "killed run B after iteration $killed_at (metrics rows: $(rows "$B/metrics.csv"))"
  [[ $killed_at -lt $((FRAMES / 200)) ]] || fail "run B was killed only after its last row"

  expect_error 2 "cannot be combined with --env" "$TRAIN" --resume "$B" --env gridworld
  expect_error 2 "cannot be combined with --set" "$TRAIN" --resume "$B" --set latent_dim=4
  expect_error 2 "HYPERX_REGISTER_KERNEL=avx3: expected none, avx2 or avx512" \
    env HYPERX_REGISTER_KERNEL=avx3 "$TRAIN" --resume "$B"
  "$TRAIN" --resume "$B" >"$WORK/B2.log"
  grep -q "resuming hyperx on treasure_mountain" "$WORK/B2.log" || fail "no resume line"
  grep -q "round differently" "$WORK/B2.log" && fail "B resumed with another kernel: $(cat "$WORK/B2.log")"
  grep -q "^done: $FRAMES frames" "$WORK/B2.log" || fail "run B did not finish: $(cat "$WORK/B2.log")"

  # The resumed run wrote what the uninterrupted one did.
  diff <(without_wall_time "$A/metrics.csv") <(without_wall_time "$B/metrics.csv") ||
    fail "metrics.csv of the resumed run differs"
  [[ $(rows "$A/metrics.csv") == $((FRAMES / 200 / 2)) ]] || fail "expected one row per evaluation"
  cmp "$A/learning_curve.png" "$B/learning_curve.png" || fail "the learning curves differ"
  for j in 0 1 2 3; do
    cmp "$A/rollouts/task$j.svg" "$B/rollouts/task$j.svg" || fail "rollouts/task$j.svg differs"
  done
  [[ $(wc -l <"$A/iterations.jsonl") == $((FRAMES / 200)) ]] || fail "iterations.jsonl: one line per iteration"
  [[ $(wc -l <"$B/iterations.jsonl") == $((FRAMES / 200)) ]] || fail "iterations.jsonl of B"

  for f in config.json metrics.csv iterations.jsonl learning_curve.png checkpoint/agent.bin \
    rollouts/task0.svg rollouts/task3.svg; do
    [[ -s $A/$f ]] || fail "$A/$f is missing or empty"
  done
  [[ $(head -c 8 "$A/learning_curve.png" | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a ]] ||
    fail "learning_curve.png is not a PNG"
  grep -q "<svg" "$A/rollouts/task0.svg" || fail "rollouts/task0.svg is not an SVG"
  grep -q "<polyline" "$A/rollouts/task0.svg" || fail "rollouts/task0.svg has no path"
  for key in '"env": "treasure_mountain"' '"method": "hyperx"' '"seed": 3' '"library_version"' \
    '"compiler"' '"cores"' '"started"' '"register_kernel": "none"' '"latent_dim": 3' \
    '"num_frames": 8000' '"cpu_kind"' '"cpu_features"'; do
    grep -q "$key" "$A/config.json" || fail "config.json lacks $key"
  done
  # The build: the commit the build wrote into its source (HYPERX_BUILD_COMMIT_SOURCE, set by
  # CTest), which is a commit of this source tree when that is a git checkout.
  build=$(json_string build "$A/config.json")
  [[ $build =~ ^([0-9a-f]{12,}(-dirty)?|unknown)$ ]] ||
    fail "config.json's build '$build' is neither a commit nor unknown"
  if [[ -n ${HYPERX_BUILD_COMMIT_SOURCE:-} ]]; then
    made=$(sed -n 's/^const char\* const build_commit = "\(.*\)";$/\1/p' "$HYPERX_BUILD_COMMIT_SOURCE")
    [[ $build == "$made" ]] || fail "config.json's build '$build' is not the build's '$made'"
  fi
  tree=$(cd "$(dirname "$0")/../.." && pwd -P)
  if [[ $(git -C "$tree" rev-parse --show-toplevel 2>/dev/null) == "$tree" && $build != unknown ]]; then
    git -C "$tree" cat-file -e "${build%-dirty}^{commit}" 2>/dev/null ||
      fail "config.json's build '$build' is not a commit of the source tree $tree"
  fi
  if grep -q "^cpu family" /proc/cpuinfo 2>/dev/null; then
    [[ $(json_string cpu_kind "$A/config.json") =~ ^family\ [0-9]+\ model\ [0-9]+$ ]] ||
      fail "config.json's cpu_kind is not 'family F model M': $(json_string cpu_kind "$A/config.json")"
  fi
  grep -q '"build_changes"' "$B/config.json" && fail "config.json of B records a change of build"
  grep -q '"resumed"' "$B/config.json" || fail "config.json of B does not record the resume"
  grep -q '"register_kernel_changes"' "$B/config.json" && fail "config.json of B records a kernel change"
  ls "$A"/rollouts/*.tmp "$A"/*.tmp 2>/dev/null && fail "temporary files left behind"

  # C: on two threads, stopped by SIGTERM (it saves a checkpoint and exits with 128 + 15), then
  # resumed on one: the threads do not change the results either (Eigen's products, as A's).
  C=$WORK/C
  rm -rf "$C"
  stop_at_first_row "$C" "$WORK/C1.log" env HYPERX_REGISTER_KERNEL=none "$TRAIN" \
    --env treasure_mountain --method hyperx --frames $FRAMES --seed 3 --threads 2 \
    --set "${TINY[@]}" --out "$C"
  grep -q "^stopped: " "$WORK/C1.log" || fail "run C did not report the stop: $(cat "$WORK/C1.log")"
  grep -q "continue with: .*--resume" "$WORK/C1.log" || fail "run C did not say how to resume"
  # D: a copy of the stopped C, resumed on a register kernel where the CPU has one: the log
  # says its products round differently, and config.json records the change from none.
  D=$WORK/D
  rm -rf "$D"
  cp -r "$C" "$D"
  changed=""
  for kernel in avx512 avx2; do
    status=0
    HYPERX_REGISTER_KERNEL=$kernel "$TRAIN" --resume "$D" >"$WORK/D.log" 2>&1 || status=$?
    if [[ $status != 0 ]]; then
      [[ $status == 2 ]] && grep -q "does not run that kernel" "$WORK/D.log" ||
        fail "resuming D with $kernel: exit $status: $(cat "$WORK/D.log")"
      continue
    fi
    note="trained with the register kernel none; HYPERX_REGISTER_KERNEL=$kernel resumes it"
    grep -q "$note with $kernel, whose products round differently" "$WORK/D.log" || fail "D: no note of the kernel change: $(cat "$WORK/D.log")"
    grep -q '"register_kernel_changes"' "$D/config.json" &&
      [[ $(grep -c '"from": "none"' "$D/config.json") == 1 ]] &&
      grep -q "\"to\": \"$kernel\"" "$D/config.json" ||
      fail "D: config.json does not record the change: $(cat "$D/config.json")"
    changed=$kernel
    break
  done
  if [[ -n $changed ]]; then
    echo "ok: a resume on the $changed kernel is noted and recorded"
  else
    echo "this CPU has no register kernel: the change of kernel on resume is not exercised"
  fi
  # C was trained by another build (config.json says so): the resume records the change.
  sed -i 's/^\( *"build": \)"[^"]*"/\1"000000000000"/' "$C/config.json"
  "$TRAIN" --resume "$C" --threads 1 >"$WORK/C2.log"
  grep -q '"build_changes"' "$C/config.json" && grep -q '"from": "000000000000"' "$C/config.json" &&
    grep -q "\"to\": \"$build\"" "$C/config.json" ||
    fail "C: config.json does not record the change of build: $(cat "$C/config.json")"
  diff <(without_wall_time "$A/metrics.csv") <(without_wall_time "$C/metrics.csv") ||
    fail "metrics.csv of the stopped and resumed run differs"

  # A new run refuses to overwrite an existing one unless asked to.
  expect_error 2 "already holds a run" "$TRAIN" --frames 400 --set "${TINY[@]}" --out "$A"

  # hyperx-eval on the finished run.
  "$EVAL" --run "$A" --tasks 5 --render >"$WORK/eval.log"
  cat "$WORK/eval.log"
  grep -Eq "episode 1: return +-?[0-9.]+ \+- [0-9.]+" "$WORK/eval.log" || fail "no return printed"
  grep -q "success" "$WORK/eval.log" || fail "no success rate printed"
  grep -q "meta-episode return" "$WORK/eval.log" || fail "no meta-episode return printed"
  [[ -s $A/eval/task4.svg && ! -e $A/eval/task5.svg ]] || fail "expected eval/task0..4.svg"
  echo "PASS"
  ;;

baselines)
  # RL2 and Humplik et al.: a run folder as every method writes it, stopped by SIGTERM and
  # resumed to the same metrics as the uninterrupted run; their fields checked by name.
  mkdir -p "$WORK"
  SMALL=(num_processes=4 policy_num_steps=50 eval_interval=2 save_interval=2 eval_tasks=3
    policy_layers=[16] latent_dim=3 encoder_gru_hidden_size=8 task_decoder_layers=[8]
    vae_batch_num_trajs=4 size_vae_buffer=20 ppo_num_minibatch=2 precollect_len=0)
  for method in rl2 humplik; do
    A=$WORK/$method.A
    B=$WORK/$method.B
    rm -rf "$A" "$B"
    "$TRAIN" --env treasure_mountain --method $method --frames 2000 --seed 5 \
      --set "${SMALL[@]}" --out "$A" >"$WORK/$method.A.log"
    grep -q "^done: 2000 frames" "$WORK/$method.A.log" ||
      fail "$method run A did not finish: $(cat "$WORK/$method.A.log")"
    for f in config.json metrics.csv iterations.jsonl learning_curve.png checkpoint/agent.bin \
      rollouts/task0.svg; do
      [[ -s $A/$f ]] || fail "$method: $A/$f is missing or empty"
    done
    grep -q "\"method\": \"$method\"" "$A/config.json" || fail "$method: config.json lacks the method"
    stop_at_first_row "$B" "$WORK/$method.B1.log" "$TRAIN" --env treasure_mountain \
      --method $method --frames 2000 --seed 5 --set "${SMALL[@]}" --out "$B"
    "$TRAIN" --resume "$B" >"$WORK/$method.B2.log"
    grep -q "resuming $method on treasure_mountain" "$WORK/$method.B2.log" ||
      fail "$method: no resume line: $(cat "$WORK/$method.B2.log")"
    diff <(without_wall_time "$A/metrics.csv") <(without_wall_time "$B/metrics.csv") ||
      fail "$method: metrics.csv of the stopped and resumed run differs"
    "$EVAL" --run "$A" --tasks 3 >"$WORK/$method.eval.log" || fail "$method: hyperx-eval failed"
    expect_error 2 "latent_dim" "$TRAIN" --method $method --frames 400 --set latent_dim=0 \
      --out "$WORK/$method.bad"
    expect_error 2 "encoder_gru_hidden_size" "$TRAIN" --method $method --frames 400 \
      --set encoder_gru_hidden_size=-3 --out "$WORK/$method.bad"
  done
  grep -q '"add_nonlinearity_to_latent": true' "$WORK/rl2.A/config.json" ||
    fail "the rl2 run's config.json does not record its latent nonlinearity"
  grep -q '"pass_state_to_policy": false' "$WORK/rl2.A/config.json" ||
    fail "the rl2 run's policy reads the state"
  grep -q '"decode_task": true' "$WORK/humplik.A/config.json" || fail "humplik decodes no task"
  expect_error 2 "add_nonlinearity_to_latent" "$TRAIN" --method varibad --frames 400 \
    --set add_nonlinearity_to_latent=true --out "$WORK/varibad.bad"
  echo "ok: rl2 and humplik train, stop, resume bit-exactly and reject bad fields"
  ;;
mpi)
  # Two processes training one agent (mpirun -np 2): one run folder written by rank 0, each
  # rank's own checkpoint, a stop agreed by both ranks, a bit-exact resume with the same count
  # of processes and a clear error with another.
  [[ -n $MPIRUN ]] || fail "no mpirun given"
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
  MPI=("$MPIRUN" -np 2 --oversubscribe)
  # Where this machine cannot start two MPI processes at all, the test is skipped (CTest's
  # SKIP_RETURN_CODE), never passed: that is the MPI installation, not hyperx-train.
  if ! probe=$("${MPI[@]}" true 2>&1); then
    echo "SKIP: '${MPI[*]} true' fails here: $probe"
    exit 77
  fi
  A=$WORK/mpiA
  B=$WORK/mpiB
  rm -rf "$A" "$B"
  mkdir -p "$WORK"
  "${MPI[@]}" "$TRAIN" --env treasure_mountain --method hyperx --frames $FRAMES --seed 3 \
    --set "${TINY[@]}" --out "$A" >"$WORK/mpiA.log" 2>&1 || fail "mpirun run A failed: $(cat "$WORK/mpiA.log")"
  grep -q "^done: $FRAMES frames" "$WORK/mpiA.log" || fail "run A did not finish: $(cat "$WORK/mpiA.log")"
  grep -q "2 processes" "$WORK/mpiA.log" || fail "run A does not say it ran on 2 processes"
  [[ $(grep -c "^done: " "$WORK/mpiA.log") == 1 ]] || fail "more than rank 0 printed the summary"
  grep -q "all-reduce" "$WORK/mpiA.log" || fail "run A does not report its all-reduce volume"
  for f in config.json metrics.csv iterations.jsonl learning_curve.png checkpoint/agent.bin \
    checkpoint/rank1/agent.bin; do
    [[ -s $A/$f ]] || fail "$A/$f is missing or empty"
  done
  grep -q '"processes": 2' "$A/config.json" || fail "config.json does not record 2 processes"
  # The frames are those of both ranks: half the iterations of a single-process run.
  [[ $(wc -l <"$A/iterations.jsonl") == $((FRAMES / 400)) ]] || fail "iterations.jsonl: expected $((FRAMES / 400)) lines"
  cmp -s "$A/checkpoint/agent.bin" "$A/checkpoint/rank1/agent.bin" &&
    fail "both ranks saved the same state (their environments should differ)"
  "$EVAL" --run "$A" --tasks 2 >"$WORK/mpiA.eval.log" ||
    fail "hyperx-eval of the 2-process run failed: $(cat "$WORK/mpiA.eval.log")"

  # B: the same run, stopped by SIGTERM to both ranks once it has a metrics row, then resumed.
  "${MPI[@]}" "$TRAIN" --env treasure_mountain --method hyperx --frames $FRAMES --seed 3 \
    --set "${TINY[@]}" --out "$B" >"$WORK/mpiB1.log" 2>&1 &
  pid=$!
  for _ in $(seq 4000); do
    [[ $(rows "$B/metrics.csv") -ge 1 ]] && break
    sleep 0.005
  done
  # The ranks' command lines start with the program (mpirun's with mpirun): signal the ranks.
  pkill -TERM -f "^$TRAIN .*--out $B" || fail "run B ended before it could be stopped"
  status=0
  wait $pid || status=$?
  [[ $status != 0 ]] || fail "run B was not stopped"
  grep -q "^stopped: " "$WORK/mpiB1.log" || fail "run B did not report the stop: $(cat "$WORK/mpiB1.log")"
  expect_error 2 "trained by 2 processes.*1" "$TRAIN" --resume "$B"
  "${MPI[@]}" "$TRAIN" --resume "$B" >"$WORK/mpiB2.log" 2>&1 || fail "resume failed: $(cat "$WORK/mpiB2.log")"
  grep -q "^done: $FRAMES frames" "$WORK/mpiB2.log" || fail "run B did not finish: $(cat "$WORK/mpiB2.log")"
  diff <(without_wall_time "$A/metrics.csv") <(without_wall_time "$B/metrics.csv") ||
    fail "metrics.csv of the resumed 2-process run differs"

  # One process under mpirun is exactly the run without it.
  C=$WORK/mpiC
  D=$WORK/mpiD
  rm -rf "$C" "$D"
  "$MPIRUN" -np 1 "$TRAIN" --env treasure_mountain --method hyperx --frames 2000 --seed 3 \
    --set "${TINY[@]}" --out "$C" >"$WORK/mpiC.log" 2>&1 || fail "mpirun -np 1 failed: $(cat "$WORK/mpiC.log")"
  "$TRAIN" --env treasure_mountain --method hyperx --frames 2000 --seed 3 \
    --set "${TINY[@]}" --out "$D" >"$WORK/mpiD.log" 2>&1 || fail "run D failed"
  diff <(without_wall_time "$C/metrics.csv") <(without_wall_time "$D/metrics.csv") ||
    fail "mpirun -np 1 trained differently from a single process"
  echo "PASS"
  ;;
sweep)
  # tools/sweep.sh: a table of runs, JOBS at a time, a job array's share, finished runs skipped.
  SWEEP=$(cd "$(dirname "$0")/../.." && pwd)/tools/sweep.sh
  S=$WORK/sweep
  rm -rf "$S"
  mkdir -p "$WORK"
  SMALLEST="num_processes=4 policy_num_steps=50 precollect_len=0 eval_tasks=2"
  {
    echo "# env method frames seed [key=value ...]"
    echo "treasure_mountain hyperx 400 1 $SMALLEST"
    echo "treasure_mountain varibad 400 1 $SMALLEST"
    echo ""
    echo "treasure_mountain hyperx 400 2 $SMALLEST   # a second seed"
  } >"$WORK/table.txt"
  name() { echo "$S/treasure_mountain_$1_num_processes4_policy_num_steps50_precollect_len0_eval_tasks2_s$2"; }
  # Element 1 of an array of 2 takes the second line only.
  TRAIN=$TRAIN ROOT=$S JOBS=2 ARRAY_INDEX=1 ARRAY_SIZE=2 "$SWEEP" "$WORK/table.txt" >"$WORK/sweep1.log"
  [[ -f $(name varibad 1)/finished ]] || fail "array element 1 did not run line 1: $(cat "$WORK/sweep1.log")"
  [[ ! -e $(name hyperx 1) && ! -e $(name hyperx 2) ]] || fail "array element 1 ran another element's lines"
  # The whole table: the finished run is skipped, the two others run side by side.
  TRAIN=$TRAIN ROOT=$S JOBS=2 "$SWEEP" <"$WORK/table.txt" >"$WORK/sweep2.log"
  grep -q "skip $(name varibad 1) (finished)" "$WORK/sweep2.log" || fail "the finished run was not skipped"
  for seed in 1 2; do
    [[ -f $(name hyperx $seed)/finished && -s $(name hyperx $seed)/metrics.csv ]] ||
      fail "run hyperx $seed did not finish: $(cat "$WORK/sweep2.log")"
  done
  grep -q '"seed": 2' "$(name hyperx 2)/config.json" || fail "seed 2 ran with another seed"
  echo "treasure_mountain hyperx 400" >"$WORK/bad_table.txt"
  expect_error 2 "bad line 'treasure_mountain hyperx 400'" env TRAIN="$TRAIN" ROOT="$S" "$SWEEP" "$WORK/bad_table.txt"
  expect_error 2 "ARRAY_INDEX: expected a number in \[0, 2\), got '2'" env TRAIN="$TRAIN" ROOT="$S" \
    ARRAY_INDEX=2 ARRAY_SIZE=2 "$SWEEP" "$WORK/table.txt"
  echo "PASS"
  ;;
bad_input)
  D=$WORK/bad
  rm -rf "$D"
  mkdir -p "$WORK"
  expect_error 2 "unknown preset 'nowhere'" "$TRAIN" --env nowhere --out "$D"
  expect_error 2 "'latnt_dim'.*did you mean 'latent_dim'" "$TRAIN" --set latnt_dim=3 --out "$D"
  expect_error 2 "unknown method 'hyperz'" "$TRAIN" --method hyperz --out "$D"
  expect_error 2 "num_frames: expected a finite number, got 'lots'" "$TRAIN" --frames lots --out "$D"
  expect_error 2 "policy_gamma: expected a value in \[0, 1\], got 1.5" \
    "$TRAIN" --set policy_gamma=1.5 --out "$D"
  expect_error 2 "expected key=value, got 'latent_dim'" "$TRAIN" --set latent_dim --out "$D"
  expect_error 2 "--seed" "$TRAIN" --seed minus-one --out "$D"
  expect_error 2 "--bogus" "$TRAIN" --bogus
  expect_error 2 "is not valid JSON" "$TRAIN" --config "$0" --out "$D"
  expect_error 2 "cannot read '$WORK/none.json'" "$TRAIN" --config "$WORK/none.json" --out "$D"
  expect_error 2 "'$WORK/nowhere' is not a directory" "$TRAIN" --resume "$WORK/nowhere"
  [[ ! -e $D ]] || fail "a rejected command created its run directory"

  # hyperx-eval on missing and damaged run directories.
  expect_error 2 "'$WORK/nowhere' is not a directory" "$EVAL" --run "$WORK/nowhere"
  expect_error 2 "--run is required" "$EVAL"
  "$TRAIN" --frames 400 --set "${TINY[@]}" --out "$D" >/dev/null
  "$EVAL" --run "$D" --tasks 2 >/dev/null || fail "hyperx-eval failed on a good run"
  expect_error 2 "--tasks: expected a number of tasks in \[1, 1e6\], got 0" "$EVAL" --run "$D" --tasks 0
  head -c 2000 "$D/checkpoint/agent.bin" >"$D/checkpoint/agent.bin.cut"
  mv "$D/checkpoint/agent.bin.cut" "$D/checkpoint/agent.bin"
  expect_error 2 "checkpoint" "$EVAL" --run "$D"
  expect_error 2 "checkpoint" "$TRAIN" --resume "$D"
  rm -r "$D/checkpoint"
  expect_error 2 "no checkpoint" "$EVAL" --run "$D"
  expect_error 2 "has no checkpoint yet" "$TRAIN" --resume "$D"
  echo '{"env": "treasure_mountain", "method"' >"$D/config.json"
  expect_error 2 "config.json' is not valid JSON" "$EVAL" --run "$D"
  echo '{"env": "treasure_mountain", "method": "hyperx", "seed": 1, "config": {"latnt_dim": 3}}' \
    >"$D/config.json"
  expect_error 2 "unknown configuration key 'latnt_dim'" "$EVAL" --run "$D"
  rm "$D/config.json"
  expect_error 2 "has no config.json" "$EVAL" --run "$D"

  # What would hang, exhaust the memory, wrap around or be silently rounded: an error naming
  # the field at once (timeout: a hang fails the test instead of stalling it).
  for kv in num_frames=1e300 ppo_num_epochs=1e12 rpf_ensemble_size=1e12 num_vae_updates=1e12     vae_batch_num_trajs=1e12 size_rpf_buffer=1e12 precollect_len=1e12 num_processes=1e12; do
    expect_error 2 "${kv%%=*}: expected a value in \[" timeout 30 "$TRAIN" --set "$kv" --out "$D"
  done
  expect_error 2 "--threads: expected a number of threads in \[1, 1024\], got 100000" \
    timeout 30 "$TRAIN" --threads 100000 --out "$D"
  expect_error 2 "--seed: expected a seed >= 0, got -1" "$TRAIN" --seed -1 --out "$D"
  expect_error 2 "cannot create the directory '$0/run'" "$TRAIN" --frames 400 --out "$0/run"
  # A run's config.json with counts that are no counts.
  "$TRAIN" --frames 400 --set "${TINY[@]}" --out "$D" --overwrite >/dev/null
  cp "$D/config.json" "$WORK/good.json"
  for bad in '"threads": -1' '"threads": 100000' '"threads": 2.5' '"seed": 3.9' '"seed": "4"'; do
    key=${bad%%:*}
    sed "s/^  $key: [^,]*,/  $bad,/" "$WORK/good.json" >"$D/config.json"
    grep -qF "  $bad," "$D/config.json" || fail "could not write $bad into config.json"
    expect_error 2 "$key must be an integer in" timeout 30 "$TRAIN" --resume "$D"
  done
  cp "$WORK/good.json" "$D/config.json"
  # A checkpoint with bytes after its checksum, or two checkpoints joined.
  cp "$D/checkpoint/agent.bin" "$WORK/good.bin"
  { cat "$WORK/good.bin"; echo junk; } >"$D/checkpoint/agent.bin"
  expect_error 2 "bytes after the checksum" timeout 30 "$EVAL" --run "$D"
  cat "$WORK/good.bin" "$WORK/good.bin" >"$D/checkpoint/agent.bin"
  expect_error 2 "bytes after the checksum" timeout 30 "$TRAIN" --resume "$D"
  cp "$WORK/good.bin" "$D/checkpoint/agent.bin"
  "$EVAL" --run "$D" --tasks 2 >/dev/null || fail "hyperx-eval failed on the restored run"
  # An empty configuration object is valid: the preset as it is.
  echo '{}' >"$WORK/empty.json"
  "$TRAIN" --frames 400 --config "$WORK/empty.json" --set "${TINY[@]}" --out "$D" --overwrite \
    >/dev/null || fail "an empty --config object was refused"
  echo "PASS"
  ;;

every_method)
  # Every environment with every method it trains with, a few updates each (the configuration
  # at test sizes): what the sanitize preset runs under ASan and UBSan. MUJOCO=1 (set by CTest)
  # where the MuJoCo tasks are built.
  mkdir -p "$WORK"
  envs=(treasure_mountain gridworld point_robot)
  [[ ${MUJOCO:-0} == 1 ]] && envs+=(sparse_cheetah_dir sparse_ant_goal)
  SMALL=(num_processes=2 policy_num_steps=50 eval_interval=2 save_interval=2 eval_tasks=2
    policy_layers=[8] latent_dim=2 encoder_gru_hidden_size=8 reward_decoder_layers=[8]
    state_decoder_layers=[8] task_decoder_layers=[8] layers_rpf_prior=[8]
    layers_rpf_predictor=[8] rpf_output_dim=4 rpf_batch_size=8 vae_batch_num_trajs=2
    size_vae_buffer=8 ppo_num_minibatch=2 precollect_len=0 size_rpf_buffer=2000)
  for env in "${envs[@]}"; do
    methods=(hyperx varibad hyperx_hyper_only hyperx_error_only varibad_state_novelty rl2 humplik)
    [[ $env == sparse_cheetah_dir ]] && methods+=(belief_oracle belief_oracle_no_bonus)
    # Enough frames for a few updates after the first finished meta-episode (AntGoal's has 6
    # episodes of 200 steps: longer iterations, fewer evaluations).
    extra=()
    case $env in
    point_robot) frames=4800 ;;
    sparse_ant_goal)
      frames=3600
      extra=(policy_num_steps=300 eval_interval=3 save_interval=3)
      ;;
    *) frames=1000 ;;
    esac
    for method in "${methods[@]}"; do
      R=$WORK/$env-$method
      rm -rf "$R"
      "$TRAIN" --env "$env" --method "$method" --frames $frames --seed 2 \
        --set "${SMALL[@]}" "${extra[@]}" --out "$R" >"$R.log" 2>&1 ||
        fail "$env $method failed: $(cat "$R.log")"
      grep -q "^done: $frames frames" "$R.log" || fail "$env $method did not finish: $(cat "$R.log")"
      grep -q '"updated": true' "$R/iterations.jsonl" || fail "$env $method never updated"
      "$EVAL" --run "$R" --tasks 2 >"$R.eval.log" 2>&1 || fail "$env $method: hyperx-eval failed"
      echo "ok: $env $method"
    done
  done
  echo "PASS"
  ;;

crash_safety)
  # SIGKILL at 24 moments (while starting, resuming, training and writing checkpoints), then a
  # resume to the end: the run equals an uninterrupted one.
  mkdir -p "$WORK"
  A=$WORK/A
  K=$WORK/K
  rm -rf "$A" "$K"
  CRASH_FRAMES=80000  # 400 iterations, a checkpoint every 4: longer than 24 short launches
  "$TRAIN" --frames $CRASH_FRAMES --seed 4 --set "${TINY[@]}" --out "$A" >"$WORK/A.log"
  # The same files without what depends on the machine: wall times and seconds.
  same_run() {
    diff <(without_wall_time "$A/metrics.csv") <(without_wall_time "$1/metrics.csv") ||
      fail "$1: metrics.csv differs from the uninterrupted run's"
    diff <(sed -E 's/, "seconds": \{[^}]*\}//' "$A/iterations.jsonl") \
      <(sed -E 's/, "seconds": \{[^}]*\}//' "$1/iterations.jsonl") ||
      fail "$1: iterations.jsonl differs from the uninterrupted run's"
    cmp "$A/learning_curve.png" "$1/learning_curve.png" || fail "$1: the learning curves differ"
    for j in 0 1 2 3; do
      cmp "$A/rollouts/task$j.svg" "$1/rollouts/task$j.svg" || fail "$1: task$j.svg differs"
    done
    # The final checkpoints hold the same agent: the same evaluation, number for number.
    diff <("$EVAL" --run "$A" --tasks 4 | grep -E "return|checkpoint at") \
      <("$EVAL" --run "$1" --tasks 4 | grep -E "return|checkpoint at") ||
      fail "$1: the final checkpoint evaluates differently"
    if find "$1" -name '*.tmp' | grep -q .; then fail "$1: temporary files left: $(find "$1" -name '*.tmp')"; fi
  }
  kills=0
  for i in $(seq 1 24); do
    if [[ -f $K/checkpoint/agent.bin ]]; then
      cmd=("$TRAIN" --resume "$K")
    else
      cmd=("$TRAIN" --frames $CRASH_FRAMES --seed 4 --set "${TINY[@]}" --out "$K" --overwrite)
    fi
    "${cmd[@]}" >>"$WORK/K.log" 2>&1 &
    pid=$!
    sleep "$(printf '0.%03d' $(((i * 37) % 180 + 20)))"  # 0.02 .. 0.2 s after the start
    if kill -KILL $pid 2>/dev/null; then kills=$((kills + 1)); fi
    wait $pid 2>/dev/null || true
  done
  echo "killed $kills times; metrics rows: $(rows "$K/metrics.csv")"
  [[ $kills -ge 20 ]] || fail "only $kills of 24 launches were killed (the run is too short)"
  if [[ -f $K/checkpoint/agent.bin ]]; then
    "$TRAIN" --resume "$K" >"$WORK/K.last.log" 2>&1 || fail "the last resume failed: $(cat "$WORK/K.last.log")"
  else
    "$TRAIN" --frames $CRASH_FRAMES --seed 4 --set "${TINY[@]}" --out "$K" --overwrite \
      >"$WORK/K.last.log" 2>&1
  fi
  grep -q "^done: $CRASH_FRAMES frames" "$WORK/K.last.log" || fail "run K did not finish"
  same_run "$K"

  # A full disk (writes to the chosen file fail with ENOSPC): exit 2 naming the file, the last
  # good checkpoint loadable, and a resume on a disk with room ends as the uninterrupted run.
  if [[ -n ${HYPERX_ENOSPC_LIB:-} ]]; then
    n=0
    for target in metrics.csv:3 iterations.jsonl:9 agent.bin.tmp:1 learning_curve.png:5; do
      n=$((n + 1))
      F=$WORK/full$n  # (a name the shim's match cannot hit)
      rm -rf "$F"
      status=0
      HYPERX_ENOSPC_MATCH=${target%%:*} HYPERX_ENOSPC_AFTER=${target##*:} LD_PRELOAD=$HYPERX_ENOSPC_LIB \
        "$TRAIN" --frames $CRASH_FRAMES --seed 4 --set "${TINY[@]}" --out "$F" \
        >"$WORK/F.log" 2>&1 || status=$?
      [[ $status == 2 ]] || fail "full disk at ${target%%:*}: exit $status, expected 2: $(cat "$WORK/F.log")"
      grep -q "cannot write '$F/[^']*${target%%:*}[^']*': No space left on device" "$WORK/F.log" ||
        fail "full disk at ${target%%:*}: the error does not name the file: $(cat "$WORK/F.log")"
      grep -q "^done" "$WORK/F.log" && fail "full disk at ${target%%:*}: reported done"
      echo "ok: full disk at ${target%%:*}: $(grep cannot "$WORK/F.log")"
      if [[ -f $F/checkpoint/agent.bin ]]; then
        "$EVAL" --run "$F" --tasks 2 >/dev/null || fail "the checkpoint left by a full disk does not load"
        "$TRAIN" --resume "$F" >"$WORK/F.resume.log" 2>&1 || fail "resume after a full disk failed"
      else
        "$TRAIN" --frames $CRASH_FRAMES --seed 4 --set "${TINY[@]}" --out "$F" --overwrite \
          >"$WORK/F.resume.log" 2>&1
      fi
      same_run "$F"
    done
  fi

  # One trainer per folder: a second one fails at once, naming the first one's process.
  L=$WORK/L
  rm -rf "$L"
  "$TRAIN" --frames $CRASH_FRAMES --seed 4 --set "${TINY[@]}" --out "$L" >"$WORK/L.log" 2>&1 &
  pid=$!
  for _ in $(seq 2000); do
    [[ -f $L/checkpoint/agent.bin ]] && break
    sleep 0.005
  done
  expect_error 2 "is in use by another process \(PID $pid\)" timeout 30 "$TRAIN" --resume "$L"
  kill -TERM $pid
  wait $pid || true
  echo "PASS"
  ;;

list)
  out=$("$TRAIN" --list) || fail "--list exited with $?"
  for word in treasure_mountain gridworld point_robot varibad_state_novelty latent_dim \
    "size of the latent task variable" weight_exploration_bonus_hyperstate; do
    grep -q -- "$word" <<<"$out" || fail "--list does not mention '$word'"
  done
  grep -Eq "rl2 +on treasure_mountain .*latent_dim=64" <<<"$out" ||
    fail "--list does not show the fields rl2 sets on Treasure Mountain"
  grep -Eq "humplik +on treasure_mountain .*decode_task=true" <<<"$out" ||
    fail "--list does not show the fields humplik sets on Treasure Mountain"
  help=$("$TRAIN" --help) || fail "--help exited with $?"
  for word in --env --method --frames --set --config --threads --resume --list --out Examples; do
    grep -q -- "$word" <<<"$help" || fail "--help does not mention '$word'"
  done
  "$EVAL" --help | grep -q -- "--render" || fail "hyperx-eval --help does not mention --render"
  echo "PASS"
  ;;

results)
  # Two seeds of HyperX and one run that changed one more field of the preset: the variant is
  # its own group in the curves and the table (the fields all runs changed are not named);
  # --peak adds the best evaluation with its frames, and refuses a column no run has; a table
  # over seeds gives each group's mean +- std.
  R=$WORK/runs
  rm -rf "$WORK"
  mkdir -p "$R"
  for run in "hyperx 1" "hyperx 2" "hyperx 1 rew_loss_coeff=0.5"; do
    read -r method seed set <<<"$run"
    "$TRAIN" --env treasure_mountain --method "$method" --frames 2000 --seed "$seed" \
      --out "$R/${method}_${seed}${set:+_v}" --set "${TINY[@]}" ${set:+"$set"} >/dev/null ||
      fail "training $run exited with $?"
  done
  out=$("$RESULTS" --runs "$R" --out "$WORK/pictures" --peak climbed_first) ||
    fail "hyperx-results exited with $?"
  expect_error 2 "--peak no_such: treasure_mountain's metrics.csv has no such column; it has iteration, frames" \
    "$RESULTS" --runs "$R" --out "$WORK/pictures" --peak climbed_first --peak no_such
  expect_error 2 "cannot create the directory '$0/p'" "$RESULTS" --runs "$R" --out "$0/p"
  grep -q "Cells: the mean of each run's last 3 evaluations" <<<"$out" || fail "cells not explained"
  grep -Eq "^\| hyperx \| 2 \| -?[0-9.]+ \+- [0-9.]+ \|" <<<"$out" ||
    fail "no mean +- std over the two seeds in: $out"
  grep -Eq "^\| hyperx rew_loss_coeff=0.5 \| 1 \| -?[0-9.]+ \|" <<<"$out" ||
    fail "no one-seed row in the table over seeds: $out"
  # hyperx-eval: --tasks as --frames (1e1 is 10), never a fraction; a negative seed refused.
  "$EVAL" --run "$R/hyperx_1" --tasks 1e1 | grep -q "evaluated 10 tasks" || fail "--tasks 1e1"
  expect_error 2 "--tasks: expected an integer, got '2.5'" "$EVAL" --run "$R/hyperx_1" --tasks 2.5
  expect_error 2 "--seed: expected a seed >= 0, got -1" "$EVAL" --run "$R/hyperx_1" --seed -1
  grep -q "^| method | seed | frames | wall time | evaluations | return_ep1 |" <<<"$out" ||
    fail "no table header in: $out"
  grep -q "| steps_to_treasure | peak climbed_first (at frames) |$" <<<"$out" ||
    fail "no peak column in: $out"
  [[ $(grep -c "^| hyperx | [12] | 2k |" <<<"$out") == 2 ]] || fail "not two hyperx rows in: $out"
  grep -q "^| hyperx rew_loss_coeff=0.5 | 1 | 2k |" <<<"$out" || fail "no variant row in: $out"
  grep -Eq "\| [0-9.]+ \([0-9.]+k?\) \|$" <<<"$out" || fail "no peak cell in: $out"
  [[ -s $WORK/pictures/treasure_mountain_learning_curves.png ]] || fail "no learning curves"
  expect_error 2 "no runs with metrics" "$RESULTS" --runs "$WORK/pictures" --out "$WORK/p2"
  echo "PASS"
  ;;

mujoco)
  # The MuJoCo tasks through the trainer: a small run of each is complete (metrics, curve,
  # pictures, checkpoint) and a run stopped after its first evaluation resumes to the same
  # metrics, curve and pictures. Sparse HalfCheetahDir with HyperX and the belief oracle,
  # Sparse AntGoal (6 episodes per task) with HyperX.
  mkdir -p "$WORK"
  run_pair() {
    local env=$1 method=$2 frames=$3
    shift 3
    local A=$WORK/$env-$method-A B=$WORK/$env-$method-B
    rm -rf "$A" "$B"
    "$TRAIN" --env "$env" --method "$method" --frames "$frames" --seed 5 --set "$@" --out "$A" \
      >"$A.log"
    grep -q "^done: $frames frames" "$A.log" || fail "$env $method did not finish: $(cat "$A.log")"
    for f in config.json metrics.csv iterations.jsonl learning_curve.png checkpoint/agent.bin \
      rollouts/task0.svg rollouts/task3.svg; do
      [[ -s $A/$f ]] || fail "$A/$f is missing or empty"
    done
    grep -q "<polyline" "$A/rollouts/task0.svg" || fail "$env: rollouts/task0.svg has no path"
    stop_at_first_row "$B" "$B.log1" "$TRAIN" --env "$env" --method "$method" --frames "$frames" \
      --seed 5 --set "$@" --out "$B"
    "$TRAIN" --resume "$B" >"$B.log2"
    grep -q "^done: $frames frames" "$B.log2" || fail "$env $method resumed did not finish"
    diff <(without_wall_time "$A/metrics.csv") <(without_wall_time "$B/metrics.csv") ||
      fail "$env $method: metrics.csv of the resumed run differs"
    cmp "$A/learning_curve.png" "$B/learning_curve.png" || fail "$env $method: curves differ"
    cmp "$A/rollouts/task0.svg" "$B/rollouts/task0.svg" || fail "$env $method: pictures differ"
    echo "ok: $env $method: $(rows "$A/metrics.csv") evaluations, resumed bit-exactly"
  }
  SMALL=(num_processes=4 policy_num_steps=50 eval_interval=4 save_interval=8 eval_tasks=2
    policy_layers=[16] latent_dim=3 encoder_gru_hidden_size=16 reward_decoder_layers=[16]
    layers_rpf_prior=[16] layers_rpf_predictor=[16] rpf_output_dim=8 rpf_batch_size=16
    vae_batch_num_trajs=4 size_vae_buffer=20 ppo_num_minibatch=2 precollect_len=0)
  run_pair sparse_cheetah_dir hyperx 4800 "${SMALL[@]}"
  run_pair sparse_cheetah_dir belief_oracle 4800 "${SMALL[@]}" size_rpf_buffer=1000
  run_pair sparse_ant_goal hyperx 4800 "${SMALL[@]}" num_processes=2 policy_num_steps=100 \
    num_vae_updates=1 size_rpf_buffer=1000
  grep -q '"env": "sparse_ant_goal"' "$WORK/sparse_ant_goal-hyperx-A/config.json" ||
    fail "config.json lacks the environment"
  expect_error 2 "needs an environment with an exact belief" "$TRAIN" --env treasure_mountain \
    --method belief_oracle --frames 1000 --out "$WORK/oracle-tm"
  ;;

*)
  fail "unknown case '$CASE'"
  ;;
esac
