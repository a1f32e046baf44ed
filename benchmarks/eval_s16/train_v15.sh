#!/bin/bash
# session 16, README "What remains" lead (1): dreamwaqpp_clearance5/'s last hour with 3 PPO epochs per iteration
# instead of 5 (more frames per hour), the one change. Rerun to resume (runs/v15 kept).
exec "$(dirname "$0")/../last_hour.sh" v15 --ppo.epochs 3
