#!/bin/bash
# session 12: after runs/v10 ends (nothing else running): every kept checkpoint of v10 and session 11's two committed
# v8 checkpoints on the 10 cm flight in one call (the same seed; this session's mujoco 4.1.0 against session 11's
# 4.0.1), then the protocol on v10's final beside v8's final.
set -e
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
while pgrep -f "out-dir runs/v10 " > /dev/null; do sleep 10; done
files=(); names=()
for f in runs/v10/checkpoint_it0*.pt runs/v10/checkpoint.pt; do
  it=$(python -c "import torch,sys;print(torch.load(sys.argv[1],weights_only=False)['iteration'])" "$f" 2>/dev/null)
  files+=("$f"); names+=("v10_${it}")
done
python recipes/evaluate.py "${files[@]}" checkpoints/dreamwaqpp_lr3e-4/checkpoint_it02000.pt \
  checkpoints/dreamwaqpp_lr3e-4/checkpoint.pt --names "${names[@]}" v8_2000 v8_2148 --weights ema \
  --sets stairs_10 --robots 256 --torch-threads 2 --out-dir runs/s12/steps_v10
python recipes/evaluate.py runs/v10/checkpoint.pt checkpoints/dreamwaqpp_lr3e-4/checkpoint.pt \
  --names v10_final v8_final --sets locomotion stairs_10_15 --robots 256 --torch-threads 2 --out-dir runs/s12/final
