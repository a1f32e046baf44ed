#!/bin/bash
# session 18, README "What remains" lead 1: a third replicate of dreamwaqpp_clearance5/'s last hour (after v19 and
# v20 from seeds 1 and 2), no change of settings, its random draws from seed 3. Rerun to resume.
SEED=3 exec "$(dirname "$0")/../last_hour.sh" v21
