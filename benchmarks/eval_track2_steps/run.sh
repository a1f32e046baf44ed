#!/bin/bash
# session 10: every kept checkpoint of runs/v7 (collapsed at ~2,126) and runs/v7c, both weights, 10 cm stairs; then
# v7c's final beside the session-9 pair on the protocol and the exteroception failures. Nothing else running.
set -e
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
for run in v7 v7c; do
  files=(); names=(); weights=()
  for f in runs/$run/checkpoint_it0*.pt runs/$run/checkpoint.pt; do
    it=$(python -c "import torch,sys;print(torch.load(sys.argv[1],weights_only=False)['iteration'])" "$f")
    for w in raw ema; do files+=("$f"); names+=("${run}_${it}_$w"); weights+=("$w"); done
  done
  python recipes/evaluate.py "${files[@]}" --names "${names[@]}" --weights "${weights[@]}" --sets stairs_10 \
    --robots 256 --torch-threads 2 --out-dir runs/s10/steps_$run
done
python recipes/evaluate.py runs/v7c/checkpoint.pt checkpoints/dreamwaqpp_ema/checkpoint.pt \
  checkpoints/dreamwaq_blind_ema/checkpoint.pt --names v7c dreamwaqpp_ema dreamwaq_blind_ema \
  --sets locomotion stairs_10_15 failures --robots 256 --torch-threads 2 --out-dir runs/s10/final
