#!/bin/bash
# session 13: after runs/v11 ends (nothing else running): every kept checkpoint of v11 on the 10 cm flight
# (256 robots, seed 0, the EMA weights as the protocol); v8's on mujoco 4.1.0 are in benchmarks/eval_s12.
set -e
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
while pgrep -f "out-dir runs/v11 " > /dev/null; do sleep 10; done
files=(); names=()
for f in runs/v11/checkpoint_it0*.pt runs/v11/checkpoint.pt; do
  it=$(python -c "import torch,sys;print(torch.load(sys.argv[1],weights_only=False)['iteration'])" "$f" 2>/dev/null)
  files+=("$f"); names+=("v11_${it}")
done
python recipes/evaluate.py "${files[@]}" --names "${names[@]}" --weights ema \
  --sets stairs_10 --robots 256 --torch-threads 2 --out-dir runs/s13/steps_v11
