# @package _global_
# A row of the paper's components ablation (+experiment=ablation_components): "Ours w/ LoD GS only", MonoGS's
# photometric tracking with UniDepth's depth prior and the LoD hash map as its backend, no loop closure.
defaults:
  - /experiment/monogs_unidepth
  - override /map: hash_lod
eval:
  paper_row: LoD GS only
