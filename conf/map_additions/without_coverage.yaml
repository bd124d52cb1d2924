# @package map
# giga's additions to the paper's map (+experiment=ablation_decoder): every one but coverage.
insertion:
  patch_offsets: true
  coverage_alpha: 0.0
decoder:
  base_color: true
  initial_opacity: 0.5
lr:
  exposure: 0.001
