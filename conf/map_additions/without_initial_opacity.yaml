# @package map
# giga's additions to the paper's map (+experiment=ablation_decoder): every one but initial_opacity.
insertion:
  patch_offsets: true
  coverage_alpha: 0.5
decoder:
  base_color: true
  initial_opacity: 0.1
lr:
  exposure: 0.001
