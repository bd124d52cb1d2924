# rerun: the run on rerun's timeline (poses, keyframe images and depth, paths, landmarks, loops, the map), saved to
# RUN_DIR/run.rrd (open it with `rerun RUN_DIR/run.rrd`) and streamed live to a viewer when connect or spawn is set.
defaults:
  - /schema/logger/rerun@_here_
  - _self_

_target_: giga.callbacks.rerun_logger.RerunLogger
