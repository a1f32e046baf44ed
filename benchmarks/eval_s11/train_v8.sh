#!/bin/bash
# session 10 (prepared), run in session 11: phase F from checkpoint_1575 (178.7 min) with the weight average from the start and a 3x smaller step
cd /work/main && . .venv/bin/activate
MUJOCO_GL=egl python recipes/dreamwaqpp.py --preset stairs --resume --out-dir runs/v8 --max-minutes 240 \
  --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 \
  --ppo.ema-decay 0.99 --keep-every 100 --ppo.lr 3e-4
