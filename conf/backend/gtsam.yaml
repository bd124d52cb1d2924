# The same Sim(3) pose graph as backend=sim3, solved by gtsam's Similarity3 factors and its LM.
# Needs: pip install 'giga-slam[gtsam]'; falls back to backend=sim3 when gtsam is missing.
_target_: giga.backend.gtsam_backend.GtsamBackend
iterations: 30
lambda_init: 1.0e-6                   # LM damping added to the diagonal of H, then Nielsen's rule
tolerance: 1.0e-6                     # stop when a step lowers the cost by less than this share
odometry_sigma: [0.02, 0.05, 0.002]   # translation m, rotation deg, log scale of an odometry edge
loop_sigma: [0.05, 0.1, 0.01]         # the same for a verified loop edge
