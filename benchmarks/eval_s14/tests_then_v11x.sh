#!/bin/bash
# session 14, one after the other, nothing else running: the README test command, the past-budget diagnostic
# (train_v11x.sh), then its kept checkpoints on the 10 cm flight.
cd /work/main && . .venv/bin/activate
while pgrep -f "eval_s14/after_v13.sh" > /dev/null; do sleep 5; done
(ruff check . && MUJOCO_GL=egl python -m pytest -q tests) > runs/s14/tests.log 2>&1
bash benchmarks/eval_s14/train_v11x.sh > runs/v11x/train.log 2>&1
bash benchmarks/eval_kept.sh v11x runs/s14/steps_v11x > runs/s14/steps_v11x.log 2>&1
