#!/bin/bash
# every kept checkpoint of runs/v5 and its final one, PPO iterate and moving average, on the two flights;
# then the final checkpoint's two weights on flat and rough ground
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
K="runs/v5/checkpoint_it01700.pt runs/v5/checkpoint_it01800.pt runs/v5/checkpoint_it01900.pt runs/v5/checkpoint_it02000.pt runs/v5/checkpoint_it02100.pt runs/v5/checkpoint_it02200.pt runs/v5/checkpoint.pt"
N="it1700 it1800 it1900 it2000 it2100 it2200 final"
for w in raw ema; do
  python recipes/evaluate.py $K --names $N --weights $w --sets stairs_10_15 --robots 256 --torch-threads 2 \
    --out-dir benchmarks/eval_ema_steps/stairs_$w
done
for w in raw ema; do
  python recipes/evaluate.py runs/v5/checkpoint.pt --names final --weights $w --sets locomotion --robots 256 \
    --torch-threads 2 --out-dir benchmarks/eval_ema_steps/locomotion_$w
done
