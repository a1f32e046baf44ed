#!/bin/bash
# session 18: after chain.sh (v19, v20 and their evaluations), the action-noise diagnostic on the three finals
# (action_noise.py), then v21's hour and its kept checkpoints from 1,600; at the session's end
# benchmarks/stop_at.sh stops it at a kept checkpoint instead (see README.md here).
cd /work/main
while pgrep -f "eval_s18/chain.sh" > /dev/null; do sleep 10; done
(. .venv/bin/activate && MUJOCO_GL=egl python benchmarks/eval_s18/action_noise.py \
  checkpoints/dreamwaqpp_clearance5/checkpoint.pt runs/v19/checkpoint.pt runs/v20/checkpoint.pt) \
  > runs/s18_action_noise.log 2>&1
benchmarks/eval_s18/train_v21.sh > runs/v21_train.log 2>&1
benchmarks/eval_kept.sh v21 runs/s18/steps_v21 1600 > runs/s18_eval_v21.log 2>&1
