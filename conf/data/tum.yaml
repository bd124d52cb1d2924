# TUM RGB-D: root[/sequence] with rgb.txt, optional depth.txt and groundtruth.txt; freiburg1/2/3 intrinsics from the folder name unless fx fy cx cy are set
_target_: giga.data.tum.TumRgbd
root: ???
sequence: null
max_dt: 0.02
fx: null
fy: null
cx: null
cy: null
start: 0
end: null
stride: 1
