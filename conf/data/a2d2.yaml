# A2D2: root[/sequence]/camera/cam_front_center/*.png with a JSON beside each, root/cams_lidars.json; no ground truth
defaults:
  - /schema/data/a2d2@_here_
  - _self_

_target_: giga.data.a2d2.A2D2
root: ???
