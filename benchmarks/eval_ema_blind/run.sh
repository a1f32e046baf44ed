#!/bin/bash
# the pair (both checkpoints' moving averages, one run), then every kept blind checkpoint, both weights, on the flights
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
python recipes/evaluate.py checkpoints/dreamwaqpp_ema/checkpoint.pt runs/blind_v5/checkpoint.pt \
  --names dreamwaqpp_ema dreamwaq_blind_ema --sets locomotion stairs_10_15 --robots 256 --torch-threads 2 \
  --out-dir benchmarks/eval_protocol_ema_pair
K="runs/blind_v5/checkpoint_it01700.pt runs/blind_v5/checkpoint_it01800.pt runs/blind_v5/checkpoint_it01900.pt runs/blind_v5/checkpoint_it02000.pt runs/blind_v5/checkpoint_it02100.pt runs/blind_v5/checkpoint_it02200.pt runs/blind_v5/checkpoint.pt"
N="it1700 it1800 it1900 it2000 it2100 it2200 final"
for w in raw ema; do
  python recipes/evaluate.py $K --names $N --weights $w --sets stairs_10_15 --robots 256 --torch-threads 2 \
    --out-dir benchmarks/eval_ema_blind/stairs_$w
done
