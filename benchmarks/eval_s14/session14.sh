#!/bin/bash
# session 14, one after the other with nothing else running: wait for the blind -5 run (train_blind_v11.sh) to end,
# the protocol on it beside dreamwaqpp_clearance5/, then v13's training, then v13's kept checkpoints on 10 cm.
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
while pgrep -f "out-dir runs/blind_v11 " > /dev/null; do sleep 10; done
python recipes/evaluate.py checkpoints/dreamwaqpp_clearance5/checkpoint.pt runs/blind_v11/checkpoint.pt \
  --names dreamwaqpp_clearance5 blind_clearance5 --sets locomotion stairs_10_15 --robots 256 --torch-threads 2 \
  --out-dir runs/s14/pair > runs/s14/pair.log 2>&1
bash benchmarks/eval_s14/train_v13.sh > runs/v13/train.log 2>&1
bash benchmarks/eval_kept.sh v13 runs/s14/steps_v13 > runs/s14/steps_v13.log 2>&1
