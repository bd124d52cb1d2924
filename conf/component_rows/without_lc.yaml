# @package _global_
# A row of the paper's components ablation (+experiment=ablation_components): the whole system without loop closure.
defaults:
  - override /loop: none
  - override /backend: none
eval:
  paper_row: w/o LC
