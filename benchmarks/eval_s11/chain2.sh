#!/bin/bash
# after v9 and its evaluation: the blind baseline through v8's schedule (frames matched: 2,148 iterations), beside it
# the final evaluations of v8 and v9 (neither depends on timing); then the pair on the protocol.
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
while pgrep -f "chain.sh" > /dev/null; do sleep 10; done
mkdir -p runs/blind_v8 && cp checkpoints/dreamwaq_blind_1575/{checkpoint.pt,metrics.csv} runs/blind_v8/
python recipes/dreamwaq.py --ablation blind --preset stairs --resume --out-dir runs/blind_v8 \
  --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 \
  --iterations 2148 --ppo.ema-decay 0.99 --keep-every 100 --ppo.lr 3e-4 > runs/blind_v8/log.txt 2>&1 &
runs/s11/final.sh > runs/s11/final.log 2>&1
wait
python recipes/evaluate.py runs/v8/checkpoint.pt runs/blind_v8/checkpoint.pt --names dreamwaqpp_lr3e-4 dreamwaq_blind_lr3e-4 \
  --sets stairs_10_15 --robots 256 --torch-threads 2 --out-dir runs/s11/pair > runs/s11/pair.log 2>&1
runs/s11/eval_run.sh blind_v8 > runs/s11/eval_blind_v8.log 2>&1
