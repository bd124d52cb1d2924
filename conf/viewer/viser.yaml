# A live web page of the run (viser): paths, keyframe frustums with images, loops, the map's splats and its render beside
# the keyframe, the run's figures. Started from a terminal, it keeps serving the final state after the run until Ctrl-C.
_target_: giga.callbacks.viser_viewer.ViserViewer
host: 127.0.0.1      # 0.0.0.0 to reach it from other machines
port: 8080           # the next free one when taken (the address is printed)
keep_serving: auto   # after the run, until Ctrl-C: auto = when started from a terminal; true: always (a script
                     # or sweep then waits for the Ctrl-C); false: exit as usual
refresh_s: 0.5       # the page is redrawn at most this often
map_every: 5         # the live map (splats seen from the newest keyframe, and their render) every this many keyframes; 0: off
max_splats: 200000   # the most opaque splats sent to the page
image_width: 320     # keyframe images and renders are sent at most this wide
frustum_images: 20   # the newest this many keyframe frustums carry their image
