#!/bin/bash
# session 13: v11 (v8's phase from checkpoint_1575 with clearance -5) plus the new cost on a foot held in the air
# past 0.5 s while commanded to move (RewardCfg.feet_air_excess -1.0, feet_air_limit 0.5 s)
cd /work/main && . .venv/bin/activate
MUJOCO_GL=egl python recipes/dreamwaqpp.py --preset stairs --resume --out-dir runs/v12 --max-minutes 240 \
  --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 \
  --ppo.ema-decay 0.99 --keep-every 100 --ppo.lr 3e-4 --env.rewards.foot-clearance -5.0 \
  --env.rewards.feet-air-excess -1.0 --env.rewards.feet-air-limit 0.5
