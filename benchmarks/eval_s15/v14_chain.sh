#!/bin/bash
# session 15: README "What remains" lead (1) on runs/v14 (checkpoints/dreamwaqpp/ + session 6's E1-E2 replayed by
# benchmarks/eval_s14/replay_e1e2.sh, to iteration 1,025): the E3 phase with clearance -5 instead of -10 (the one
# change), to the lineage time at which session 6's E3 ended (178.7 min), then dreamwaqpp_clearance5/'s command
# (7-16 cm, lr 3e-4, weight average, -5) to 240 min. Between the two, the E3 end against session 6's
# checkpoint_1575.pt (E3 at -10, the start of dreamwaqpp_clearance5/'s phase) on the 10 cm flight.
# Resumable: run it again; a finished phase exits after one collection, the evaluation is skipped once written.
set -e
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
while pgrep -f "eval_s14/replay_e1e2.sh" > /dev/null; do sleep 10; done
[ -f runs/v14/checkpoint_e3end.pt ] || {
  python recipes/dreamwaqpp.py --preset stairs --resume --out-dir runs/v14 --max-minutes 178.7 --keep-every 100 \
    --env.rewards.foot-clearance -5.0
  cp runs/v14/checkpoint.pt runs/v14/checkpoint_e3end.pt
}
[ -f runs/s15/e3/results.json ] || python recipes/evaluate.py runs/v14/checkpoint_e3end.pt \
  checkpoints/dreamwaqpp_clearance/checkpoint_1575.pt --names v14_e3end clearance_1575 --sets stairs_10 \
  --robots 256 --torch-threads 2 --out-dir runs/s15/e3
python recipes/dreamwaqpp.py --preset stairs --resume --out-dir runs/v14 --max-minutes 240 \
  --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 \
  --ppo.ema-decay 0.99 --keep-every 100 --ppo.lr 3e-4 --env.rewards.foot-clearance -5.0
