#!/bin/bash
# dreamwaqpp_clearance5/'s last hour (7-16 cm stairs, lr 3e-4, weight average from the start, clearance -5, a kept
# checkpoint every 100 iterations) branched into runs/RUN from checkpoints/dreamwaqpp_clearance/checkpoint_1575.pt
# (178.7 min) to the lineage's 240 min, with EXTRA arguments appended (the one change a run makes):
#   benchmarks/last_hour.sh RUN [EXTRA...]     e.g. benchmarks/last_hour.sh v15 --ppo.epochs 3
# The branch is set up once (checkpoint and its metrics.csv rows up to 1,575); rerun the same command to resume.
run=${1:?usage: $0 RUN [EXTRA...]}; shift
cd /work/main && . .venv/bin/activate
if [ ! -f "runs/$run/checkpoint.pt" ]; then
  mkdir -p "runs/$run"
  cp checkpoints/dreamwaqpp_clearance/checkpoint_1575.pt "runs/$run/checkpoint.pt"
  head -1576 checkpoints/dreamwaqpp_clearance/metrics.csv > "runs/$run/metrics.csv"
fi
python recipes/dreamwaqpp.py --preset stairs --resume --out-dir "runs/$run" --max-minutes 240 \
  --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 --ppo.ema-decay 0.99 --keep-every 100 \
  --ppo.lr 3e-4 --env.rewards.foot-clearance -5.0 "$@"
