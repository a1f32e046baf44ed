#!/bin/bash
# session 11: after the blind baseline through v8's schedule: v8's final and best kept checkpoint and the blind one,
# weight averages, on the protocol (one call: the side-by-side table); v8's two on seed 1; then the test suite. Nothing else running.
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
while pgrep -f "out-dir runs/blind_v8 " > /dev/null; do sleep 5; done
python recipes/evaluate.py runs/v8/checkpoint.pt runs/v8/checkpoint_it02000.pt runs/blind_v8/checkpoint.pt \
  --names dreamwaqpp_lr3e-4 dreamwaqpp_lr3e-4_2000 dreamwaq_blind_lr3e-4 \
  --sets locomotion stairs_10_15 --robots 256 --torch-threads 2 --out-dir runs/s11/final > runs/s11/final.log 2>&1
python recipes/evaluate.py runs/v8/checkpoint.pt runs/v8/checkpoint_it02000.pt --names dreamwaqpp_lr3e-4 \
  dreamwaqpp_lr3e-4_2000 --sets stairs_10 --robots 256 --seed 1 --torch-threads 2 --out-dir runs/s11/seed1 \
  > runs/s11/seed1.log 2>&1
( time bash -c 'ruff check . && MUJOCO_GL=egl python -m pytest -q tests' ) > runs/s11/tests.log 2>&1
