#!/bin/bash
# session 17, one after the other on the 2 cores: v17's kept checkpoints once its training ends, then v18's hour,
# then v18's kept checkpoints (logs in runs/s17_*.log).
cd /work/main
benchmarks/eval_kept.sh v17 runs/s17/steps_v17 1600 > runs/s17_eval_v17.log 2>&1
benchmarks/eval_s17/train_v18.sh > runs/v18_train.log 2>&1
benchmarks/eval_kept.sh v18 runs/s17/steps_v18 1600 > runs/s17_eval_v18.log 2>&1
