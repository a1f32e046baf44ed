#!/bin/bash
# session 16 (started at its end), README "What remains" lead (1): dreamwaqpp_clearance5/'s last hour with 8
# minibatches per epoch instead of 4, the one change: twice the gradient steps per iteration at, by expectation,
# about the same cost (the minibatches are processed in chunks of 1,024 samples either way), the other side of
# v15's trade (3 epochs: fewer steps, more frames, climbed less). Rerun to resume (runs/v17 kept; a call cut by a
# session's end loses at most the 25 iterations since its last checkpoint).
exec "$(dirname "$0")/../last_hour.sh" v17 --ppo.minibatches 8
