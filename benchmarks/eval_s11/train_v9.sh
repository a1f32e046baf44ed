#!/bin/bash
# session 11: v8 (phase F from checkpoint_1575, weight average, lr 3e-4) with the camera corrupted less in training:
# no robot at the high point-noise level (10-30 cm), calibration error 0.05 rad / 3 cm instead of 0.2-0.1 rad / 10 cm.
cd /work/main && . .venv/bin/activate
MUJOCO_GL=egl python recipes/dreamwaqpp.py --preset stairs --resume --out-dir runs/v9 --max-minutes 240 \
  --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 \
  --ppo.ema-decay 0.99 --keep-every 100 --ppo.lr 3e-4 \
  --obs.point-noise.probabilities 0.7 0.3 0.0 \
  --obs.sensor-bias.rpy-range 0.05 0.05 0.05 --obs.sensor-bias.xyz-range 0.03 0.03 0.03
