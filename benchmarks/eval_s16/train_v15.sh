#!/bin/bash
# session 16, README "What remains" lead (1): dreamwaqpp_clearance5/'s last hour (7-16 cm stairs, lr 3e-4, weight
# average, clearance -5) from checkpoint_1575.pt (178.7 min) to the lineage's 240 min, with 3 PPO epochs per
# iteration instead of 5 (more frames per hour), the one change. Rerun to resume (runs/v15 kept).
cd /work/main && . .venv/bin/activate
if [ ! -f runs/v15/checkpoint.pt ]; then
  mkdir -p runs/v15
  cp checkpoints/dreamwaqpp_clearance/checkpoint_1575.pt runs/v15/checkpoint.pt
  head -1576 checkpoints/dreamwaqpp_clearance/metrics.csv > runs/v15/metrics.csv
fi
python recipes/dreamwaqpp.py --preset stairs --resume --out-dir runs/v15 --max-minutes 240 \
  --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 --ppo.ema-decay 0.99 --keep-every 100 \
  --ppo.lr 3e-4 --env.rewards.foot-clearance -5.0 --ppo.epochs 3
