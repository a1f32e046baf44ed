#!/bin/bash
# session 13: v8 (phase from checkpoint_1575, 178.7 min; 3x smaller step, weight average) with half the clearance weight (-5 against the stairs preset's -10)
cd /work/main && . .venv/bin/activate
MUJOCO_GL=egl python recipes/dreamwaqpp.py --preset stairs --resume --out-dir runs/v11 --max-minutes 240 \
  --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 \
  --ppo.ema-decay 0.99 --keep-every 100 --ppo.lr 3e-4 --env.rewards.foot-clearance -5.0
