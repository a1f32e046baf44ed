#!/bin/bash
# session 19: the other side of train_v22.sh (std capped at 0.2: 52.7 %, more stalls): dreamwaqpp_clearance5/'s last
# hour (its random draws: no --seed, paired with runs/v11 and v22) with the action std held at 0.7 or more
# (`--actor-critic.min-std 0.7`; the per-joint std at checkpoint_1575.pt is 0.40-0.58 and fell to about 0.45 by the
# end of the uncapped draws). Rerun to resume.
exec "$(dirname "$0")/../last_hour.sh" v23 --actor-critic.min-std 0.7
