# Depth Anything V2 metric depth via transformers (pip install 'giga-slam[depth]'), weights from the Hugging Face cache.
_target_: giga.depth.depth_anything.DepthAnythingV2
model: depth-anything/Depth-Anything-V2-Metric-Outdoor-Large-hf  # indoor: depth-anything/Depth-Anything-V2-Metric-Indoor-Large-hf
revision: null                   # HF commit of the model repo; null: main as cached
input_size: 518                  # network input (multiple of 14): the frame is scaled until one side reaches it
max_depth: null                  # metres the head spans; null: the checkpoint's (80 outdoor, 20 indoor)
device: ${device}
cache: null                      # folder of an on-disk depth cache shared by runs, e.g. depth.cache=~/.cache/giga/depth
