# @package map
# giga's additions to the paper's map (+experiment=ablation_decoder): only points added where the map renders thinner than alpha 0.5.
insertion:
  patch_offsets: false
  coverage_alpha: 0.5
decoder:
  base_color: false
  initial_opacity: 0.1
lr:
  exposure: 0.01
