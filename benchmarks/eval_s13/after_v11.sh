#!/bin/bash
# session 13: after runs/v11 ends (nothing else running): every kept checkpoint of v11 on the 10 cm flight
# (256 robots, seed 0, the EMA weights as the protocol); v8's on mujoco 4.1.0 are in benchmarks/eval_s12.
exec /work/main/benchmarks/eval_kept.sh v11 runs/s13/steps_v11
