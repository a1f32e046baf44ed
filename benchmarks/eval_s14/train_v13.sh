#!/bin/bash
# session 14: v11 (phase from checkpoint_1575, 178.7 min; lr 3e-4, weight average, clearance -5) with the clearance
# weight halved again (-2.5): the next point of the -10 -> -5 trend (76.6 -> 85.5 % on the 10 cm flight).
# Set-up (once): mkdir runs/v13 && cp checkpoints/dreamwaqpp_clearance/checkpoint_1575.pt runs/v13/checkpoint.pt
#   && head -1576 checkpoints/dreamwaqpp_clearance/metrics.csv > runs/v13/metrics.csv
cd /work/main && . .venv/bin/activate
MUJOCO_GL=egl python recipes/dreamwaqpp.py --preset stairs --resume --out-dir runs/v13 --max-minutes 240 \
  --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 \
  --ppo.ema-decay 0.99 --keep-every 100 --ppo.lr 3e-4 --env.rewards.foot-clearance -2.5
