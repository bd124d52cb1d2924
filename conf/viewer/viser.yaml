# A live web page of the run (viser): paths, keyframe frustums with images, loops, the map's splats and its render beside
# the keyframe, the run's figures. Started from a terminal, it keeps serving the final state after the run until Ctrl-C.
defaults:
  - /schema/viewer/viser@_here_
  - _self_

_target_: giga.callbacks.viser_viewer.ViserViewer
