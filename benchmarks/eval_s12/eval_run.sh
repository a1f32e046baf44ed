#!/bin/bash
# session 11 (kept for session 12): every kept checkpoint of runs/$1 (ema weights) on the 10 cm flight, 256 robots; nothing else running.
set -e
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
run=$1
while pgrep -f "out-dir runs/$run " > /dev/null; do sleep 10; done
files=(); names=()
for f in runs/$run/checkpoint_it0*.pt runs/$run/checkpoint.pt; do
  it=$(python -c "import torch,sys;print(torch.load(sys.argv[1],weights_only=False)['iteration'])" "$f" 2>/dev/null)
  files+=("$f"); names+=("${run}_${it}")
done
python recipes/evaluate.py "${files[@]}" --names "${names[@]}" --weights ema --sets stairs_10 \
  --robots 256 --torch-threads 2 --out-dir runs/s12/steps_$run
