# @package _global_
# A row of the paper's components ablation (+experiment=ablation_components): MonoGS on RGB alone.
defaults:
  - /experiment/monogs
eval:
  paper_row: MonoGS
