# @package map
# giga's additions to the paper's map (+experiment=ablation_decoder): only a new anchor's Gaussians on the pixels around it.
insertion:
  patch_offsets: true
  coverage_alpha: 0.0
decoder:
  base_color: false
  initial_opacity: 0.1
lr:
  exposure: 0.01
