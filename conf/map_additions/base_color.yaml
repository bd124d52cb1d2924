# @package map
# giga's additions to the paper's map (+experiment=ablation_decoder): only a base colour per Gaussian under the MLP's.
insertion:
  patch_offsets: false
  coverage_alpha: 0.0
decoder:
  base_color: true
  initial_opacity: 0.1
lr:
  exposure: 0.01
