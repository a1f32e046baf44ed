#!/bin/bash
# session 19: dreamwaqpp_clearance5/'s last hour (its random draws: no --seed, paired with runs/v11) with the action
# std capped at 0.2 (`--actor-critic.max-std 0.2`; at checkpoint_1575.pt the per-joint std is 0.40-0.58). The
# session's reward_terms.py found a stalled robot paid less (0.0129 against 0.0203 per step) and valued lower by
# the critic than a moving one, with no worse a height map: the freeze is a fixed point of the mean policy, which
# the training noise shakes the robot out of. Rerun to resume.
exec "$(dirname "$0")/../last_hour.sh" v22 --actor-critic.max-std 0.2
