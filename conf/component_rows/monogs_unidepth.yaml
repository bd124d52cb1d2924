# @package _global_
# A row of the paper's components ablation (+experiment=ablation_components): MonoGS with UniDepth's depth.
defaults:
  - /experiment/monogs_unidepth
eval:
  paper_row: MonoGS + UniDepth
