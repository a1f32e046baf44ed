#!/bin/bash
# session 10: phase F from checkpoint_1575 (178.7 min) with the weight average from the start and the tracking reward x2
cd /work/main && . .venv/bin/activate
MUJOCO_GL=egl python recipes/dreamwaqpp.py --preset stairs --resume --out-dir runs/v7 --max-minutes 240 \
  --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 \
  --ppo.ema-decay 0.99 --keep-every 100 --env.rewards.lin-vel-tracking 2.0
