# MonoGS-style direct tracking: each pose optimised by Adam against the map's render (needs map= and
# renderer=), from a constant-velocity prediction; keyframes by MonoGS's overlap/translation rule.
_target_: giga.tracker.photometric.tracker.PhotometricTracker
render_width: 160            # pixels the view is rendered and compared at (height in proportion)
iterations: 100              # Adam steps per frame at most (MonoGS: 100)
lr:                          # Adam's step sizes
  rotation: 0.003            # radians per step (MonoGS cam_rot_delta)
  translation: 0.01          # tracker units (m with a metric depth model) per step
  exposure: 0.01
exposure: true               # optimise an affine brightness exp(a) * colour + b with the pose
min_alpha: 0.5               # pixels count where the render is at least this opaque
min_gradient: 0.01           # colour pixels count where the image gradient (Sobel / 8, in [0, 1]) reaches this
depth_weight: 0.05           # loss = (1 - w) L1 colour + w L1 depth, where the frame has depth (MonoGS alpha 0.95)
patience: 20                 # stop when the loss has not improved for this many steps
min_improvement: 1.0e-4      # relative loss decrease that counts as an improvement
min_coverage: 0.1            # less of the view covered by the map: the frame is lost (prediction returned)
first_pose: identity         # identity | gt (the dataset's pose of the first frame, when it has one)
keyframes:
  min_overlap: 0.9           # MonoGS kf_overlap: coverage below this and ...
  min_translation: 0.05      # ... a move of this many median scene depths make a keyframe
  translation: 0.08          # a move of this many median depths makes one in any case
  max_interval: 10           # and so do this many frames since the last keyframe (0: off)
landmarks:                   # depth=none: the points a new keyframe gives the map
  stride: 4                  # one every this many pixels ...
  initial_depth: 2.0         # ... at the rendered depth, or at this depth where nothing is rendered (MonoGS)
  initial_depth_noise: 0.1   # multiplicative log-normal noise on those depths
seed: ${seed}
