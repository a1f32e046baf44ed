#!/bin/bash
# session 13 (started at its end, 19:49; may not finish in the session): the blind baseline through v11's phase
# (clearance -5), to v11's 2,027 iterations; resumable with the same command (runs/blind_v11, not committed)
cd /work/main && . .venv/bin/activate
MUJOCO_GL=egl python recipes/dreamwaq.py --ablation blind --preset stairs --resume --out-dir runs/blind_v11 \
  --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 --iterations 2027 \
  --ppo.ema-decay 0.99 --keep-every 100 --ppo.lr 3e-4 --env.rewards.foot-clearance -5.0
