#!/bin/bash
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
K="runs/v6/checkpoint_it02000.pt runs/v6/checkpoint_it02100.pt runs/v6/checkpoint_it02200.pt runs/v6/checkpoint_it02300.pt runs/v6/checkpoint.pt"
N="it2000 it2100 it2200 it2300 final"
for w in raw ema; do
  python recipes/evaluate.py $K --names $N --weights $w --sets stairs_10_15 --robots 256 --torch-threads 2 \
    --out-dir benchmarks/eval_ema_ramp/stairs_$w
done
for w in raw ema; do
  python recipes/evaluate.py runs/v6/checkpoint.pt --names final --weights $w --sets locomotion --robots 256 \
    --torch-threads 2 --out-dir benchmarks/eval_ema_ramp/locomotion_$w
done
