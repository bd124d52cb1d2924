# @package _global_
# A row of the paper's components ablation (+experiment=ablation_components): the whole system, as the default preset.
eval:
  paper_row: w/ LC
