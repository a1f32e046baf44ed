#!/bin/bash
# session 19: dreamwaqpp_clearance5/'s last hour (its random draws: no --seed, paired with runs/v11) with the action
# std capped at 0.2 (`--actor-critic.max-std 0.2`; at checkpoint_1575.pt the per-joint std is 0.40-0.58). This
# session's reward_terms.py: a stalled robot is paid less (0.0129 against 0.0203 per step) and valued lower by the
# critic than a moving one, and its height map is no worse; session 18's action_noise.py: the training noise frees
# part of the stalls at evaluation but costs more in missteps. So the mean policy is trained here under less noise,
# closer to how it is evaluated. Rerun to resume.
exec "$(dirname "$0")/../last_hour.sh" v22 --actor-critic.max-std 0.2
