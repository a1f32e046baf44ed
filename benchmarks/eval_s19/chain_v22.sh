#!/bin/bash
# train_v22.sh to 240 min, then every kept checkpoint and the final one on the 10 cm flight (weight average).
cd /work/main
benchmarks/eval_s19/train_v22.sh
benchmarks/eval_kept.sh v22 runs/s19/steps_v22 1600
