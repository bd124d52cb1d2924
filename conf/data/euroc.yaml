# EuRoC MAV: root[/sequence]/mav0/cam0/{data/,data.csv,sensor.yaml}, optional mav0/state_groundtruth_estimate0/data.csv
defaults:
  - /schema/data/euroc@_here_
  - _self_

_target_: giga.data.euroc.EurocMav
root: ???
