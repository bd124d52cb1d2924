# UniDepth metric depth (GigaSLAM's prior): V2 ViT-L14 at pinned weights; needs the unidepth package (the error says how).
_target_: giga.depth.unidepth.UniDepth
version: v2                      # v2 | v1
backbone: vitl14                 # v2: vitl14 | vits14; v1: vitl14 | cnvnxtl
revision: null                   # HF commit of lpiccinelli/unidepth-<version>-<backbone>; null: giga's pin (v2), else main
resolution_level: null           # v2 only, 0-10: the network's pixel budget, speed vs detail; null: 10 (the most)
interpolation_mode: null         # v2 only, depth upsampling: bilinear | nearest-exact | nearest | bicubic; null: bilinear
long_side: null                  # shrink frames to this longer side (px) before the network, e.g. 640; null: as they are
use_predicted_intrinsics: false  # true: UniDepth estimates the camera (returned with the depth); false: the dataset's
device: ${device}
cache: null                      # folder of an on-disk depth cache shared by runs, e.g. depth.cache=~/.cache/giga/depth
