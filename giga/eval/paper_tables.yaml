# The GigaSLAM paper's published figures (ICCV 2025, ../shared/paper/gigaslam.tex), for giga-report
# to put beside a sweep's own. Each table: where it comes from, the settings that pick a row
# (`match`: override keys, config-group choices or config keys of a job), and per row the paper's
# figures under giga's metrics.json names (a figure giga has no counterpart for keeps its own name).
# `methods` holds the other rows of the paper's table, for reference; the report compares with `rows`.

kitti_tracking:
  caption: "Camera tracking, ATE RMSE (m), KITTI 00-10 (paper Table 1)"
  source: tab:table1
  match: [data.sequence, loop]
  figures: [ate_rmse_m]
  rows:   # GigaSLAM with loop closure (loop=dbow) and without (loop=none)
    - {data.sequence: "00", loop: dbow, ate_rmse_m: 6.83}
    - {data.sequence: "01", loop: dbow, ate_rmse_m: 127.39}
    - {data.sequence: "02", loop: dbow, ate_rmse_m: 11.30}
    - {data.sequence: "03", loop: dbow, ate_rmse_m: 2.18}
    - {data.sequence: "04", loop: dbow, ate_rmse_m: 1.88}
    - {data.sequence: "05", loop: dbow, ate_rmse_m: 4.36}
    - {data.sequence: "06", loop: dbow, ate_rmse_m: 2.11}
    - {data.sequence: "07", loop: dbow, ate_rmse_m: 2.12}
    - {data.sequence: "08", loop: dbow, ate_rmse_m: 7.04}
    - {data.sequence: "09", loop: dbow, ate_rmse_m: 3.94}
    - {data.sequence: "10", loop: dbow, ate_rmse_m: 2.18}
    - {data.sequence: "00", loop: none, ate_rmse_m: 7.09}
    - {data.sequence: "01", loop: none, ate_rmse_m: 129.74}
    - {data.sequence: "02", loop: none, ate_rmse_m: 12.34}
    - {data.sequence: "03", loop: none, ate_rmse_m: 2.49}
    - {data.sequence: "04", loop: none, ate_rmse_m: 2.25}
    - {data.sequence: "05", loop: none, ate_rmse_m: 5.92}
    - {data.sequence: "06", loop: none, ate_rmse_m: 2.61}
    - {data.sequence: "07", loop: none, ate_rmse_m: 2.59}
    - {data.sequence: "08", loop: none, ate_rmse_m: 9.48}
    - {data.sequence: "09", loop: none, ate_rmse_m: 4.03}
    - {data.sequence: "10", loop: none, ate_rmse_m: 2.27}
  methods:  # sequences 00-10
    ORB-SLAM2 (w/o LC): [40.65, 502.20, 47.82, 0.94, 1.30, 29.95, 40.82, 16.04, 43.09, 38.77, 5.42]
    ORB-SLAM2 (w/ LC): [6.03, 508.34, 14.76, 1.02, 1.57, 4.04, 11.16, 2.19, 38.85, 8.39, 6.63]
    LDSO: [9.32, 11.68, 31.98, 2.85, 1.22, 5.10, 13.55, 2.96, 129.02, 21.64, 17.36]
    DF-VO: [14.45, 117.40, 19.69, 1.00, 1.39, 3.61, 3.20, 0.98, 7.63, 8.36, 3.13]
    DROID-VO: [98.43, 84.20, 108.80, 2.58, 0.93, 59.27, 64.40, 24.20, 64.55, 71.80, 16.91]
    DPVO: [113.21, 12.69, 123.40, 2.09, 0.68, 58.96, 54.78, 19.26, 115.90, 75.10, 13.63]
    DROID-SLAM: [92.10, 344.60, 107.61, 2.38, 1.00, 118.50, 62.47, 21.78, 161.60, 72.32, 118.70]
    DPV-SLAM: [112.80, 11.50, 123.53, 2.50, 0.81, 57.80, 54.86, 18.77, 110.49, 76.66, 13.65]
    DPV-SLAM++: [8.30, 11.86, 39.64, 2.50, 0.78, 5.74, 11.60, 1.52, 110.90, 76.70, 13.70]

kitti_rendering:
  caption: "Rendering, PSNR / SSIM / LPIPS, KITTI 00-10 (paper Table 3)"
  source: table:kitti_render
  match: [data.sequence]
  figures: [psnr, ssim, lpips]
  rows:
    - {data.sequence: "00", psnr: 24.14, ssim: 0.96, lpips: 0.28}
    - {data.sequence: "01", psnr: 24.91, ssim: 0.96, lpips: 0.33}
    - {data.sequence: "02", psnr: 22.71, ssim: 0.95, lpips: 0.33}
    - {data.sequence: "03", psnr: 24.40, ssim: 0.95, lpips: 0.33}
    - {data.sequence: "04", psnr: 25.22, ssim: 0.96, lpips: 0.30}
    - {data.sequence: "05", psnr: 24.92, ssim: 0.96, lpips: 0.28}
    - {data.sequence: "06", psnr: 24.17, ssim: 0.96, lpips: 0.30}
    - {data.sequence: "07", psnr: 24.88, ssim: 0.97, lpips: 0.25}
    - {data.sequence: "08", psnr: 23.42, ssim: 0.94, lpips: 0.29}
    - {data.sequence: "09", psnr: 23.03, ssim: 0.95, lpips: 0.34}
    - {data.sequence: "10", psnr: 24.09, ssim: 0.95, lpips: 0.35}

voxel_hierarchy:
  caption: "Level-of-detail ablation on KITTI 06: voxel sizes [0.1, 0.25, 1, 5, 25] m, bands [20, 40, 80, 160] m (paper Table 5)"
  source: tab:voxel_hierarchy
  match: [map.lod.levels]
  figures: [frustum_anchors_total, psnr, gpu_memory_gib]
  rows:
    - {map.lod.levels: 1, frustum_anchors_total: 411612, psnr: 24.29, gpu_memory_gib: 22.46}
    - {map.lod.levels: 2, frustum_anchors_total: 223627, psnr: 24.64, gpu_memory_gib: 15.82}
    - {map.lod.levels: 3, frustum_anchors_total: 116639, psnr: 24.05, gpu_memory_gib: 11.77}
    - {map.lod.levels: 4, frustum_anchors_total: 34721, psnr: 24.21, gpu_memory_gib: 9.46}
    - {map.lod.levels: 5, frustum_anchors_total: 21342, psnr: 24.17, gpu_memory_gib: 8.62}

components:
  caption: "Ablation of components, ATE (m) on KITTI 06 (paper Table 4)"
  source: tab:ablation
  match: [eval.paper_row]
  figures: [ate_rmse_m]
  rows:
    - {eval.paper_row: MonoGS, ate_rmse_m: 137.22}
    - {eval.paper_row: MonoGS + UniDepth, ate_rmse_m: 100.03}
    - {eval.paper_row: LoD GS only, ate_rmse_m: 47.33}
    - {eval.paper_row: w/o LC, ate_rmse_m: 2.61}
    - {eval.paper_row: w/ LC, ate_rmse_m: 2.11}

kitti360_tracking:
  caption: "Camera tracking, ATE RMSE (m), KITTI-360 (paper Table 2, its KITTI-360 half)"
  source: tab:kitti360
  match: [data.sequence, loop]
  figures: [ate_rmse_m]
  rows:
    - {data.sequence: "2013_05_28_drive_0000_sync", loop: dbow, ate_rmse_m: 17.72}
    - {data.sequence: "2013_05_28_drive_0002_sync", loop: dbow, ate_rmse_m: 34.98}
    - {data.sequence: "2013_05_28_drive_0003_sync", loop: dbow, ate_rmse_m: 27.55}
    - {data.sequence: "2013_05_28_drive_0004_sync", loop: dbow, ate_rmse_m: 40.54}
    - {data.sequence: "2013_05_28_drive_0005_sync", loop: dbow, ate_rmse_m: 20.46}
    - {data.sequence: "2013_05_28_drive_0006_sync", loop: dbow, ate_rmse_m: 19.12}
    - {data.sequence: "2013_05_28_drive_0007_sync", loop: dbow, ate_rmse_m: 197.33}
    - {data.sequence: "2013_05_28_drive_0009_sync", loop: dbow, ate_rmse_m: 13.22}
    - {data.sequence: "2013_05_28_drive_0010_sync", loop: dbow, ate_rmse_m: 53.03}
    - {data.sequence: "2013_05_28_drive_0000_sync", loop: none, ate_rmse_m: 25.53}
    - {data.sequence: "2013_05_28_drive_0002_sync", loop: none, ate_rmse_m: 56.59}
    - {data.sequence: "2013_05_28_drive_0003_sync", loop: none, ate_rmse_m: 29.13}
    - {data.sequence: "2013_05_28_drive_0004_sync", loop: none, ate_rmse_m: 116.15}
    - {data.sequence: "2013_05_28_drive_0005_sync", loop: none, ate_rmse_m: 20.51}
    - {data.sequence: "2013_05_28_drive_0006_sync", loop: none, ate_rmse_m: 28.52}
    - {data.sequence: "2013_05_28_drive_0007_sync", loop: none, ate_rmse_m: 203.02}
    - {data.sequence: "2013_05_28_drive_0009_sync", loop: none, ate_rmse_m: 16.83}
    - {data.sequence: "2013_05_28_drive_0010_sync", loop: none, ate_rmse_m: 56.35}
  methods:  # drives 0000, 0002, 0003, 0004, 0005, 0006, 0007, 0009, 0010
    DROID-SLAM: [110.07, 233.87, 10.79, 169.11, 139.02, 113.81, 577.39, 165.34, 220.36]

fourseasons_tracking:
  caption: "Camera tracking, ATE RMSE (m), 4Seasons (paper Table 2, its 4 Seasons half)"
  source: tab:kitti360
  match: [data.sequence, loop]
  figures: [ate_rmse_m]
  rows:
    - {data.sequence: business_campus, loop: dbow, ate_rmse_m: 7.33}
    - {data.sequence: office_loop, loop: dbow, ate_rmse_m: 21.12}
    - {data.sequence: old_town, loop: dbow, ate_rmse_m: 67.89}
    - {data.sequence: neighborhood, loop: dbow, ate_rmse_m: 6.28}
    - {data.sequence: city_loop, loop: dbow, ate_rmse_m: 362.13}
    - {data.sequence: business_campus, loop: none, ate_rmse_m: 8.81}
    - {data.sequence: office_loop, loop: none, ate_rmse_m: 36.85}
    - {data.sequence: old_town, loop: none, ate_rmse_m: 69.71}
    - {data.sequence: neighborhood, loop: none, ate_rmse_m: 7.48}
    - {data.sequence: city_loop, loop: none, ate_rmse_m: 372.64}
  methods:  # Business Campus, Office Loop, Old Town, Neighborhood, City Loop
    DROID-SLAM: [OOM, 175.63, OOM, 158.19, OOM]

kitti_drift:
  caption: "KITTI devkit drift without loop closure, t_err (%) and r_err (deg / 100 m), KITTI 00-10 (paper appendix)"
  source: tab:t/r_drift
  match: [data.sequence]
  figures: [kitti_t_err_pct, kitti_r_err_deg_per_100m]
  rows:
    - {data.sequence: "00", kitti_t_err_pct: 1.38, kitti_r_err_deg_per_100m: 0.43}
    - {data.sequence: "01", kitti_t_err_pct: 41.08, kitti_r_err_deg_per_100m: 0.92}
    - {data.sequence: "02", kitti_t_err_pct: 1.49, kitti_r_err_deg_per_100m: 0.39}
    - {data.sequence: "03", kitti_t_err_pct: 2.21, kitti_r_err_deg_per_100m: 0.58}
    - {data.sequence: "04", kitti_t_err_pct: 2.23, kitti_r_err_deg_per_100m: 0.19}
    - {data.sequence: "05", kitti_t_err_pct: 1.49, kitti_r_err_deg_per_100m: 0.39}
    - {data.sequence: "06", kitti_t_err_pct: 1.6, kitti_r_err_deg_per_100m: 0.39}
    - {data.sequence: "07", kitti_t_err_pct: 1.06, kitti_r_err_deg_per_100m: 0.47}
    - {data.sequence: "08", kitti_t_err_pct: 2.29, kitti_r_err_deg_per_100m: 0.61}
    - {data.sequence: "09", kitti_t_err_pct: 1.05, kitti_r_err_deg_per_100m: 0.28}
    - {data.sequence: "10", kitti_t_err_pct: 1.19, kitti_r_err_deg_per_100m: 2.27}
  methods:  # t_err then r_err, sequences 00-10
    DF-VO: [[2.33, 39.46, 3.24, 2.21, 1.43, 1.09, 1.15, 0.63, 2.18, 2.4, 1.82], [0.63, 0.5, 0.49, 0.38, 0.3, 0.25, 0.39, 0.29, 0.32, 0.24, 0.38]]
    ORB-SLAM w/o LC: [[11.43, 107.57, 10.34, 0.97, 1.3, 9.04, 14.56, 9.77, 11.46, 9.3, 2.57], [0.58, 0.89, 0.26, 0.19, 0.27, 0.26, 0.26, 0.36, 0.28, 0.26, 0.32]]
