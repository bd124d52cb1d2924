# @package map
# giga's additions to the paper's map (+experiment=ablation_decoder): every one but base_color.
insertion:
  patch_offsets: true
  coverage_alpha: 0.5
decoder:
  base_color: false
  initial_opacity: 0.5
lr:
  exposure: 0.001
