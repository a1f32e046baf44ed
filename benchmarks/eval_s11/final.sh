#!/bin/bash
# session 11: the two runs' final checkpoints and v8's best kept one (weight average) on the protocol and the
# exteroception failures; dreamwaqpp_ema/ and dreamwaq_blind_ema/ have these figures from session 10 (same seed, same
# evaluation code). Then the 10 cm flight on another seed for v8's two.
set -e
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
python recipes/evaluate.py runs/v8/checkpoint.pt runs/v8/checkpoint_it02000.pt runs/v9/checkpoint.pt \
  --names v8_lr3e-4 v8_lr3e-4_2000 v9_lr3e-4_cleaner_camera \
  --sets locomotion stairs_10_15 failures --robots 256 --torch-threads 2 --out-dir runs/s11/final
python recipes/evaluate.py runs/v8/checkpoint.pt runs/v8/checkpoint_it02000.pt --names v8_lr3e-4 v8_lr3e-4_2000 \
  --sets stairs_10 --robots 256 --seed 1 --torch-threads 2 --out-dir runs/s11/seed1
