# The paper's Sim(3) pose graph (odometry + loop edges over all keyframes), giga's own LM solver.
defaults:
  - /schema/backend/sim3@_here_
  - _self_

_target_: giga.backend.sim3.Sim3Backend
