# Any folder of images in name order, with an intrinsics YAML (fx, fy, cx, cy; default root/intrinsics.yaml)
_target_: giga.data.folder.ImageFolder
root: ???
intrinsics: null
fps: 10.0
start: 0
end: null
stride: 1
