# A video file read with OpenCV, with an intrinsics YAML (fx, fy, cx, cy; default the video path with .yaml)
_target_: giga.data.video.VideoFile
root: ???
intrinsics: null
fps: null
start: 0
end: null
stride: 1
