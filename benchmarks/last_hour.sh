#!/bin/bash
# dreamwaqpp_clearance5/'s last hour (7-16 cm stairs, lr 3e-4, weight average from the start, clearance -5, a kept
# checkpoint every 100 iterations) branched into runs/RUN from checkpoints/dreamwaqpp_clearance/checkpoint_1575.pt
# (178.7 min) to the lineage's 240 min, with EXTRA arguments appended (the one change a run makes):
#   benchmarks/last_hour.sh RUN [EXTRA...]          e.g. benchmarks/last_hour.sh v15 --ppo.epochs 3
#   SEED=S benchmarks/last_hour.sh RUN [EXTRA...]   a replicate: the branch's generators start from seed S (the
#                                                   terrain is drawn from S too) instead of the checkpoint's states
# The branch is set up once (python -m dwqpp.training.branch); rerun the same command to resume.
run=${1:?usage: [SEED=S] $0 RUN [EXTRA...]}; shift
cd /work/main && . .venv/bin/activate
seed=()
if [ -n "$SEED" ]; then seed=(--seed "$SEED"); fi
if [ ! -f "runs/$run/checkpoint.pt" ]; then
  python -m dwqpp.training.branch checkpoints/dreamwaqpp_clearance/checkpoint_1575.pt "runs/$run" \
    ${SEED:+--reseed} || exit 1
fi
python recipes/dreamwaqpp.py --preset stairs --resume --out-dir "runs/$run" --max-minutes 240 \
  --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 --ppo.ema-decay 0.99 --keep-every 100 \
  --ppo.lr 3e-4 --env.rewards.foot-clearance -5.0 "${seed[@]}" "$@"
