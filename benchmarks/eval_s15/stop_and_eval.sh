#!/bin/bash
# session 15, at its end: stop runs/v14 right after its checkpoint at iteration STOP (a multiple of 100, so it is
# also kept), then every kept checkpoint of the last phase (from 1,500) on the 10 cm flight, nothing else running.
# runs/v14 resumes with benchmarks/eval_s15/v14_chain.sh (its E3 phase and evaluation are skipped once done).
stop=${1:?usage: $0 STOP}
cd /work/main
f=$(printf "runs/v14/checkpoint_it%05d.pt" "$stop")
until [ -f "$f" ]; do sleep 5; done
sleep 5                                         # the kept copy is written after checkpoint.pt
pkill -f "eval_s15/v14_chain.sh"; pkill -f "out-dir runs/v14 "
while pgrep -f "out-dir runs/v14 " > /dev/null; do sleep 2; done
# the kept checkpoints from 1,500 (the E3 phase's earlier ones hold no average); checkpoint.pt is the kept STOP
benchmarks/eval_kept.sh v14 runs/s15/steps_v14 1500
