# @package map
# giga's additions to the paper's map (+experiment=ablation_decoder): only the slower exposure learning rate (0.001; the paper: 0.01).
insertion:
  patch_offsets: false
  coverage_alpha: 0.0
decoder:
  base_color: false
  initial_opacity: 0.1
lr:
  exposure: 0.001
