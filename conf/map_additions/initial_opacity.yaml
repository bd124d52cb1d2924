# @package map
# giga's additions to the paper's map (+experiment=ablation_decoder): only the new Gaussians' opacity 0.5 (the paper: 0.1).
insertion:
  patch_offsets: false
  coverage_alpha: 0.0
decoder:
  base_color: false
  initial_opacity: 0.5
lr:
  exposure: 0.01
