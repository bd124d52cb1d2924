# The paper's Sim(3) pose graph (odometry + loop edges over all keyframes), giga's own LM solver.
_target_: giga.backend.sim3.Sim3Backend
iterations: 30
lambda_init: 1.0e-6                   # LM damping added to the diagonal of H, then Nielsen's rule
tolerance: 1.0e-6                     # stop when a step lowers the cost by less than this share
odometry_sigma: [0.02, 0.05, 0.002]   # translation m, rotation deg, log scale of an odometry edge
loop_sigma: [0.05, 0.1, 0.01]         # the same for a verified loop edge
