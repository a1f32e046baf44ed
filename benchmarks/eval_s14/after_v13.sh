#!/bin/bash
# session 14, after session14.sh (nothing else running): every kept checkpoint of the blind -5 run on the 10 cm
# flight, then the readout-cast benchmark.
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
while pgrep -f "eval_s14/session14.sh" > /dev/null; do sleep 10; done
bash benchmarks/eval_kept.sh blind_v11 runs/s14/steps_blind_v11 > runs/s14/steps_blind_v11.log 2>&1
python benchmarks/eval_s14/readout_cast.py --num-envs 1024 --rounds 6 --steps 20 > runs/s14/readout_cast.txt 2>&1
