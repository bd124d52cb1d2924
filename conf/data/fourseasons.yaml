# 4Seasons: root[/sequence]/undistorted_images/cam0/<ns>.png, GNSSPoses.txt or result.txt, calibration/undistorted_calib_0.txt
_target_: giga.data.fourseasons.FourSeasons
root: ???
sequence: null
start: 0
end: null
stride: 1
