#!/bin/bash
# session 13: after runs/v12 ends (nothing else running): every kept checkpoint of v12 on the 10 cm flight, then
# the issue's protocol on v11's and v12's finals beside v8's final and the blind baseline's (the committed pair of
# session 11), then a second seed of the 10 cm flight for v11's and v12's finals. 256 robots, EMA weights.
set -e
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
benchmarks/eval_kept.sh v12 runs/s13/steps_v12
python recipes/evaluate.py runs/v11/checkpoint.pt runs/v12/checkpoint.pt checkpoints/dreamwaqpp_lr3e-4/checkpoint.pt \
  checkpoints/dreamwaq_blind_lr3e-4/checkpoint.pt --names v11_final v12_final v8_final blind_lr3e-4 \
  --sets locomotion stairs_10_15 --robots 256 --torch-threads 2 --out-dir runs/s13/final
python recipes/evaluate.py runs/v11/checkpoint.pt runs/v12/checkpoint.pt --names v11_final v12_final \
  --sets stairs_10 --robots 256 --seed 1 --torch-threads 2 --out-dir runs/s13/seed1
