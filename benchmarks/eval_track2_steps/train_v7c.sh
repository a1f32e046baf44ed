#!/bin/bash
# session 10: runs/v7 again on the code with env.action_clip (default 10): the same run until the clamp first binds
cd /work/main && . .venv/bin/activate
MUJOCO_GL=egl python recipes/dreamwaqpp.py --preset stairs --resume --out-dir runs/v7c --max-minutes 240 \
  --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 \
  --ppo.ema-decay 0.99 --keep-every 100 --env.rewards.lin-vel-tracking 2.0
