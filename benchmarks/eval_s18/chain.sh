#!/bin/bash
# session 18, one after the other on the 2 cores: v19 resumed from its 1,800 checkpoint to 240 min, its kept
# checkpoints from 1,900 on, then v20's hour (seed 2), then v20's kept checkpoints (logs in runs/*.log).
cd /work/main
benchmarks/eval_s17/train_v19.sh >> runs/v19_train.log 2>&1
benchmarks/eval_kept.sh v19 runs/s18/steps_v19 1900 > runs/s18_eval_v19.log 2>&1
benchmarks/eval_s18/train_v20.sh > runs/v20_train.log 2>&1
benchmarks/eval_kept.sh v20 runs/s18/steps_v20 1600 > runs/s18_eval_v20.log 2>&1
