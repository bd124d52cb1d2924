# A2D2: root[/sequence]/camera/cam_front_center/*.png with a JSON beside each, root/cams_lidars.json; no ground truth
_target_: giga.data.a2d2.A2D2
root: ???
sequence: null
start: 0
end: null
stride: 1
