# rerun: the run on rerun's timeline (poses, keyframe images and depth, paths, landmarks, loops, the map), saved to
# RUN_DIR/run.rrd (open it with `rerun RUN_DIR/run.rrd`) and streamed live to a viewer when connect or spawn is set.
_target_: giga.callbacks.rerun_logger.RerunLogger
save: true           # write RUN_DIR/run.rrd
connect: null        # a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy (start it with `rerun`)
spawn: false         # start a native viewer (needs a display)
image_width: 480     # keyframe images and depth are sent at most this wide
max_map_points: 200000  # the final map's most opaque splat centres
group: null          # rerun's application id; null: giga, or a sweep's folder name for its jobs
