# A video file read with OpenCV, with an intrinsics YAML (fx, fy, cx, cy; default the video path with .yaml)
defaults:
  - /schema/data/video@_here_
  - _self_

_target_: giga.data.video.VideoFile
root: ???
