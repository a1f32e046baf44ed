#!/bin/bash
# session 14 (started at its end; continues in a later session by running this script again: each phase resumes from
# runs/v14/checkpoint.pt and one that is done exits after one collection): the session-6 phases E1 and E2 of
# checkpoints/dreamwaqpp_clearance/ replayed from checkpoints/dreamwaqpp/ (424 iterations, 60.1 min) with their
# commands (checkpoints/README.md), on the current code, to iteration 1,025 (123.1 min in session 6). Both already use
# clearance -5; README "What remains" lead (1) then continues from 1,025 with -5 instead of E3's -10.
# Set-up (once): cp -r checkpoints/dreamwaqpp runs/v14
set -e
cd /work/main && . .venv/bin/activate
export MUJOCO_GL=egl
E1="--env.terrain.proportions 0.0625 0.125 0.0625 0.0625 0.375 0.1875 0.0625 0.0625 --env.terrain.min-step-height 0.02
    --env.commands.yaw-rate -0.25 0.25 --env.rewards.foot-clearance -5.0"
python recipes/dreamwaqpp.py --resume --out-dir runs/v14 --max-minutes 240 --iterations 675 $E1
python recipes/dreamwaqpp.py --resume --out-dir runs/v14 --max-minutes 240 --iterations 1025 $E1 \
  --env.rewards.foot-clearance-lookahead 0.1
