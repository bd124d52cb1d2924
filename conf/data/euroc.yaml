# EuRoC MAV: root[/sequence]/mav0/cam0/{data/,data.csv,sensor.yaml}, optional mav0/state_groundtruth_estimate0/data.csv
_target_: giga.data.euroc.EurocMav
root: ???
sequence: null
start: 0
end: null
stride: 1
