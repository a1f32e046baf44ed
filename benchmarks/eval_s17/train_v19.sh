#!/bin/bash
# session 17 (started at its end), README "What remains" lead 1: a replicate of dreamwaqpp_clearance5/'s last hour
# itself, no change of settings, its random draws from seed 1 instead of checkpoint_1575.pt's generator states
# (python -m dwqpp.training.branch --reseed). Rerun to resume (the resumes restore the branch's own states).
SEED=1 exec "$(dirname "$0")/../last_hour.sh" v19
