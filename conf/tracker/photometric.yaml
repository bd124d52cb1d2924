# MonoGS-style direct tracking: each pose optimised by Adam against the map's render (needs map= and
# renderer=), from a constant-velocity prediction; keyframes by MonoGS's overlap/translation rule.
defaults:
  - /schema/tracker/photometric@_here_
  - _self_

_target_: giga.tracker.photometric.tracker.PhotometricTracker
seed: ${seed}
