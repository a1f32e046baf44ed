#!/bin/bash
# session 17: dreamwaqpp_clearance5/'s last hour with forward commands in the issue's protocol range, vx in [0.3, 1.0]
# m/s instead of the preset's [0, 1] (the one change). Reading behind it (not measured): at a command of 0.2 m/s
# standing still earns exp(-4 · 0.2²) = 85 % of the tracking reward, and about a tenth of the preset's commands
# are zeroed (||v_xy|| < 0.2 m/s), so the stairs phase keeps teaching the policy to stand; the misses on the flight
# are freezes of 3-5 s at a 0.6 m/s command (session 12). With vx >= 0.3 no command is zeroed and standing still pays
# at most exp(-4 · 0.3²) = 70 %. Rerun to resume.
exec "$(dirname "$0")/../last_hour.sh" v18 --env.commands.lin-vel-x 0.3 1.0
