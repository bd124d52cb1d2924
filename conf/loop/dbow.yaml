# Bag-of-words loop detection (DBoW2-style, pure Python) with geometric verification; runs on a
# background thread beside tracking. The authors' defaults where they give one.
defaults:
  - /schema/loop/dbow@_here_
  - _self_

_target_: giga.loop.dbow.DBoWLoopDetector
