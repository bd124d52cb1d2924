# 4Seasons: root[/sequence]/undistorted_images/cam0/<ns>.png, GNSSPoses.txt or result.txt, calibration/undistorted_calib_0.txt
defaults:
  - /schema/data/fourseasons@_here_
  - _self_

_target_: giga.data.fourseasons.FourSeasons
root: ???
