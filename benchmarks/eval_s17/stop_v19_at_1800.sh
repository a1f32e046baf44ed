#!/bin/bash
# session 17's end: stop v19 once its 1,800 checkpoint is kept (checkpoint.pt is written first, then copied, so
# nothing is lost; rerunning train_v19.sh resumes there), then evaluate its kept checkpoints so far as the other
# runs (eval_kept.sh waits for the training process to end).
cd /work/main
until [ -f runs/v19/checkpoint_it01800.pt ]; do sleep 5; done
sleep 5
pkill -f "out-dir runs/v19 "
benchmarks/eval_kept.sh v19 runs/s17/steps_v19_partial 1600 > runs/s17_eval_v19_partial.log 2>&1
