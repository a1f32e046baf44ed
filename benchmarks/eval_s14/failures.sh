#!/bin/bash
# session 14, alone after the test suite: does dreamwaqpp_clearance5/ use its camera on the 10 cm flight? (the
# failures set: white noise, missing, frozen, miscalibrated points; session 10 ran it on dreamwaqpp_ema/)
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
python recipes/evaluate.py checkpoints/dreamwaqpp_clearance5/checkpoint.pt --names dreamwaqpp_clearance5 \
  --sets failures --robots 256 --torch-threads 2 --out-dir runs/s14/failures
