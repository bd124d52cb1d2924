# Embedded procedural city drive (no files): kilometres through a grid of blocks, exact poses and z-depth
_target_: giga.data.synthetic_city.SyntheticCity
n_frames: 3000          # frames at 10 Hz; the route grows as long as they need (20000 works)
width: 480              # image size, pixels
height: 144
seed: 0                 # buildings, route, red lights
step_m: 1.0             # metres driven per frame
start: 0                # frame selection, as every dataset
end: null
stride: 1
grid:
  blocks_x: 4           # blocks of the grid across x and along z (at least 1 each)
  blocks_z: 4
  street_spacing: 72.0  # metres between the centre lines of parallel streets (at least 30)
building_height: 1.0    # scale of the facades' heights
red_lights: 0.25        # share of the intersections reached where the car waits at a red light
red_light_frames: 30    # frames it waits there (0: no red lights)
stops: null             # [[frame, length], ...]: the car waits length frames from raw frame `frame`
speeds: null            # [[frame, factor], ...]: from raw frame `frame` on it drives factor * step_m per frame
