#!/bin/bash
# Stop runs/RUN right after its checkpoint at iteration STOP (a multiple of --keep-every, so it is kept: the run
# resumes there with the command that started it), then evaluate its kept checkpoints from FROM_ITERATION on:
#   benchmarks/stop_at.sh RUN STOP OUT_DIR FROM_ITERATION [PATTERN...]
# e.g. benchmarks/stop_at.sh v21 1900 runs/s18/steps_v21_partial 1600 eval_s18/chain_v21.sh
# PATTERNs (pkill -f) stop the scripts that would go on after the run (a chain); the run itself is matched by
# "out-dir runs/RUN ". Sessions 15 and 17 did this with their own scripts (eval_s15/stop_and_eval.sh,
# eval_s17/stop_v19_at_1800.sh).
run=$1; stop=$2; out=$3; from=$4
[ -n "$run" ] && [ -n "$stop" ] && [ -n "$out" ] && [ -n "$from" ] || {
  echo "usage: $0 RUN STOP OUT_DIR FROM_ITERATION [PATTERN...]" >&2; exit 2; }
shift 4
cd /work/main || exit 1
f=$(printf "runs/%s/checkpoint_it%05d.pt" "$run" "$stop")
until [ -f "$f" ]; do sleep 5; done
sleep 5                                         # the kept copy is written after checkpoint.pt
for p in "$@"; do                               # not this script, whose own command line holds the PATTERNs
  for pid in $(pgrep -f "$p"); do [ "$pid" = $$ ] || kill "$pid" 2>/dev/null; done
done
pkill -f "out-dir runs/$run "
exec "$(dirname "$0")/eval_kept.sh" "$run" "$out" "$from"
