#!/bin/bash
# session 16, lead (2): the same last hour as dreamwaqpp_clearance5/ (from checkpoint_1575.pt, 178.7 min, to the
# lineage's 240 min) without the entropy bonus (--loss.ppo.entropy-coeff 0, the preset's 0.01), so the policy's
# exploration std can fall: it stayed at about 0.46 from iteration 150 to 2,027 (metrics loss_entropy), and sampled
# actions climb less than the means (62.9 against 76.6 %, session 12), so training acts noisier than the evaluated
# policy. EPOCHS (default 5) is the other setting (lead 1's 3 epochs, runs/v15). Rerun to resume.
epochs=${EPOCHS:-5}
cd /work/main && . .venv/bin/activate
if [ ! -f runs/v16/checkpoint.pt ]; then
  mkdir -p runs/v16
  cp checkpoints/dreamwaqpp_clearance/checkpoint_1575.pt runs/v16/checkpoint.pt
  head -1576 checkpoints/dreamwaqpp_clearance/metrics.csv > runs/v16/metrics.csv
fi
python recipes/dreamwaqpp.py --preset stairs --resume --out-dir runs/v16 --max-minutes 240 \
  --env.terrain.min-step-height 0.07 --env.terrain.max-step-height 0.16 --ppo.ema-decay 0.99 --keep-every 100 \
  --ppo.lr 3e-4 --env.rewards.foot-clearance -5.0 --ppo.epochs "$epochs" --loss.ppo.entropy-coeff 0.0
