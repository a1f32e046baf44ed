#!/bin/bash
# session 12: session 11's phase F (benchmarks/eval_s11/train_v8.sh) with the clearance cost's foot-speed factor
# capped at 1 m/s. Iterations 1,576-1,600 ran with --max-minutes 240; this session's machine runs ~1.65x slower than
# session 11's (1,270 against 2,100 frames/s), so the run was restarted at 1,600 to reach v8's 2,148 iterations
# (the same frames) and its wall time is reported as it is.
cd /work/main && . .venv/bin/activate
MUJOCO_GL=egl python recipes/dreamwaqpp.py --preset stairs --resume --out-dir runs/v10 --max-minutes 330 \
  --iterations 2148 --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 \
  --ppo.ema-decay 0.99 --keep-every 100 --ppo.lr 3e-4 --env.rewards.foot-clearance-speed-cap 1.0
