#!/bin/bash
# session 18, README "What remains" lead 1: a second replicate of dreamwaqpp_clearance5/'s last hour (after v19 from
# seed 1), no change of settings, its random draws from seed 2 (python -m dwqpp.training.branch --reseed).
# Rerun to resume.
SEED=2 exec "$(dirname "$0")/../last_hour.sh" v20
