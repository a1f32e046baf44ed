#!/bin/bash
# session 16, lead (2): dreamwaqpp_clearance5/'s last hour without the entropy bonus (--loss.ppo.entropy-coeff 0,
# the preset's 0.01; 5 epochs as there), so the policy's exploration std can fall: it stayed at about 0.46 from
# iteration 150 to 2,027 (metrics loss_entropy), and sampled actions climb less than the means (62.9 against
# 76.6 %, session 12), so training acts noisier than the evaluated policy. Rerun to resume (runs/v16 kept).
exec "$(dirname "$0")/../last_hour.sh" v16 --loss.ppo.entropy-coeff 0.0
