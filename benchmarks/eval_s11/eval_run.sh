#!/bin/bash
# session 11: every kept checkpoint of runs/$1 (ema weights) on the 10 cm flight, 256 robots; nothing else running.
exec /work/main/benchmarks/eval_kept.sh "$1" "runs/s11/steps_$1"
