"""dwqpp: DreamWaQ++ obstacle-aware quadruped locomotion on TorchRL and MuJoCo.

Shape legend used in every ``# [..]`` comment of the package:

    N  robots (envs) / batch          T  time steps (collector output)
    H  proprioceptive history (5)     D  proprioceptive dim (45)
    K  point-cloud frames in memory   P  points per frame (scan)
    A  actions (12)                   Z  latent dim (32 for z^p, z^e; 64 for z^pe)
    S  physics substeps per control step (4)
    G  height-scan points (187 = 17 x 11)

Equation numbers refer to the DreamWaQ++ paper, counted in order of appearance (``docs/reference.md``,
"Equations index").
"""

__version__ = "0.1.0"
