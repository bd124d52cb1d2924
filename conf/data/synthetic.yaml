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
