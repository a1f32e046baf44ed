#!/bin/bash
# session 14, a diagnostic past the 4-hour budget (the checkpoints it writes do not count for the bar):
# dreamwaqpp_clearance5/ (240.0 min) resumed with its own command for 30 more minutes, a checkpoint kept every 50
# iterations, to measure how far past 240 min the -5 phase's rise goes (it was still rising at its end).
# Set-up (once): mkdir runs/v11x && cp checkpoints/dreamwaqpp_clearance5/{checkpoint.pt,metrics.csv} runs/v11x/
cd /work/main && . .venv/bin/activate
MUJOCO_GL=egl python recipes/dreamwaqpp.py --preset stairs --resume --out-dir runs/v11x --max-minutes 270 \
  --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 \
  --ppo.ema-decay 0.99 --keep-every 50 --ppo.lr 3e-4 --env.rewards.foot-clearance -5.0
