# The same Sim(3) pose graph as backend=sim3 (its settings), solved by gtsam's Similarity3 factors and its LM.
# Needs: pip install 'giga-slam[gtsam]'; falls back to backend=sim3 when gtsam is missing.
defaults:
  - /schema/backend/gtsam@_here_
  - _self_

_target_: giga.backend.gtsam_backend.GtsamBackend
