#!/bin/bash
# session 16 (started at its end), README "What remains" lead (1): dreamwaqpp_clearance5/'s last hour (from
# checkpoint_1575.pt, 178.7 min, to the lineage's 240 min) with 8 minibatches per epoch instead of 4, the one
# change: twice the gradient steps per iteration at, by expectation, about the same cost (the minibatches are processed in chunks of
# 1,024 samples either way), the other side of v15's trade (3 epochs: fewer steps, more frames, climbed less).
# Rerun to resume (runs/v17 kept; a call cut by a session's end loses at most the 25 iterations since its last
# checkpoint).
cd /work/main && . .venv/bin/activate
if [ ! -f runs/v17/checkpoint.pt ]; then
  mkdir -p runs/v17
  cp checkpoints/dreamwaqpp_clearance/checkpoint_1575.pt runs/v17/checkpoint.pt
  head -1576 checkpoints/dreamwaqpp_clearance/metrics.csv > runs/v17/metrics.csv
fi
python recipes/dreamwaqpp.py --preset stairs --resume --out-dir runs/v17 --max-minutes 240 \
  --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 --ppo.ema-decay 0.99 --keep-every 100 \
  --ppo.lr 3e-4 --env.rewards.foot-clearance -5.0 --ppo.minibatches 8
