#!/bin/bash
# Every kept checkpoint of runs/RUN (checkpoint_it0*.pt, then the final checkpoint.pt) on the 10 cm flight, weight
# average (ema), 256 robots, seed 0, in one call, once the run's training has ended (nothing else running):
#   benchmarks/eval_kept.sh RUN OUT_DIR [FROM_ITERATION]   e.g. benchmarks/eval_kept.sh v11 runs/s13/steps_v11
# Names are RUN_ITERATION. FROM_ITERATION (default 0) skips earlier checkpoints (e.g. those of a phase without a
# weight average, which --weights ema refuses); checkpoint.pt is skipped when it is the same iteration as a kept one.
# Sessions 11 and 13 called this through their own scripts.
set -e
run=$1; out=$2; from=${3:-0}
[ -n "$run" ] && [ -n "$out" ] || { echo "usage: $0 RUN OUT_DIR [FROM_ITERATION]" >&2; exit 2; }
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
while pgrep -f "out-dir runs/$run " > /dev/null; do sleep 10; done
files=(); names=()
for f in runs/$run/checkpoint_it0*.pt runs/$run/checkpoint.pt; do
  it=$(python -c "import torch,sys;print(torch.load(sys.argv[1],weights_only=False)['iteration'])" "$f" 2>/dev/null)
  [ "$it" -ge "$from" ] || continue
  [[ " ${names[*]} " == *" ${run}_${it} "* ]] && continue    # checkpoint.pt equal to the last kept one
  files+=("$f"); names+=("${run}_${it}")
done
python recipes/evaluate.py "${files[@]}" --names "${names[@]}" --weights ema --sets stairs_10 \
  --robots 256 --torch-threads 2 --out-dir "$out"
