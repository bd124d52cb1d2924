# @package map
# giga's additions to the paper's map (+experiment=ablation_decoder): the paper's map on the CPU budget: none of giga's additions.
insertion:
  patch_offsets: false
  coverage_alpha: 0.0
decoder:
  base_color: false
  initial_opacity: 0.1
lr:
  exposure: 0.01
