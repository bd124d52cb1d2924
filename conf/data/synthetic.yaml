# Embedded procedural street loop (no files): one lap around a city block with exact poses and z-depth
_target_: giga.data.synthetic.SyntheticStreet
n_frames: 150
width: 480
height: 144
seed: 0
step_m: 1.0
start: 0
end: null
stride: 1
building_height: 1.0   # scale of the facades' heights (ablation_lod lowers them to see far)
hills_distance: 0.0    # metres to a ring of hills around the block (0: none)
hills_height: 40.0     # their height, metres
block_aspect: 1.875    # long side / short side of the block (ablation_lod: long straight streets)
stops: null             # [[frame, length], ...]: the car waits length frames from raw frame `frame`
speeds: null            # [[frame, factor], ...]: from raw frame `frame` on it drives factor * step_m per frame
sequence: null          # a sequence name with a number ("07", "2013_05_28_drive_0007_sync"): the street drawn
                        # with that seed, so a sweep over data.sequence (+experiment=gigaslam_kitti +smoke=small)
                        # runs here; null: data.seed
