# giga: the GigaSLAM pipeline. Pick components by group: `giga data=kitti tracker=gt map=none`.
# Groups: data, tracker, depth, map, renderer, loop, backend, logger, viewer (+experiment=NAME).
defaults:
  - data: synthetic
  - tracker: dfvo
  - depth: unidepth
  - map: hash_lod        # the paper's map (100 steps per keyframe); without CUDA it falls back to hash_lod_cpu
  - renderer: gsplat     # falls back to the native CPU rasteriser without CUDA
  - loop: dbow
  - backend: sim3
  - logger: none
  - viewer: none
  - _self_

seed: 0
device: auto       # torch device of every network: auto (CUDA when present) | cpu | cuda:N

mapping:
  window_recent: 4   # recent keyframes optimised with each new keyframe
  window_random: 2   # plus this many random past keyframes
  asynchronous: auto # the map on its own thread beside tracking: auto = where it runs on CUDA (on CPU cores
                     # a thread does not pay); false: in the caller (reproducible with any tracker)
  max_behind: 2      # keyframes queued for the map before tracking waits for it

callbacks: {}      # more callbacks beside logger and viewer, by name (giga/callbacks/configured.py):
                   # +callbacks.NAME._target_=package.module.Class; callbacks.NAME=null turns one off
resume: null       # a run folder: continue that run from its checkpoint (`giga resume=outputs/...`)

checkpoint:
  # Every this many keyframes the run's whole state goes to <run dir>/checkpoint.pt (removed when
  # the run completes), for `giga resume=RUN_DIR` after a crash. 0: none.
  every_keyframes: 25

memory:
  # Keyframes whose image and depth stay in memory; older ones are re-read from the dataset (their
  # depth from <run dir>/spill) when mapping, refinement or evaluation asks for them. null: all kept.
  resident_keyframes: 16

output:
  save_map: true     # map.ply when the map can be saved
  keyframe_images: true  # keyframe_images/: keyframes whose frame came from no image file, for giga-export
  progress: auto     # auto | rich | log | none
  resources_every: 100  # a line of resources.jsonl (time, CPU, memory, map size) every this many frames

eval:
  alignment: sim3    # ATE alignment: sim3 (monocular default) | se3 | none
  image_metrics: true
  lpips: true
  render_width: 480  # views are rendered this wide and upsampled bicubically for the metrics (paper)
  heldout_every: 5   # every 5th non-keyframe is kept as a novel view for psnr_novel etc.
  max_lost_fraction: 0.5  # more frames lost than this share: status degraded, exit code 3
  paper_table: null  # the paper's table this run reproduces (giga/eval/paper_tables.yaml): giga-report sets its figures beside ours
  paper_row: null    # the row of that table, where no setting tells it (the components ablation)
  objective: null    # a metrics.json key the run returns to a sweeper that optimises it (hydra/sweeper=optuna)

hydra:
  run:
    dir: ${giga_fresh_dir:outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}}  # -1, -2, ... when the second is taken
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    name: giga     # the log file is <run dir>/giga.log
    chdir: false
  help:
    app_name: giga
    template: |-
      giga: large-scale monocular SLAM with hierarchical Gaussian splats (GigaSLAM, ICCV 2025).

      With no arguments giga runs the whole pipeline on the embedded synthetic street and writes
      trajectories, metrics.json and the map to a new folder under outputs/.

      Usage: giga [group=option ...] [key=value ...]      one run
             giga -m key=a,b ...                          a sweep (one job per value)
             giga resume=RUN_DIR                          continue a stopped run

      == Choose a component or dataset (group=option) ==

      $APP_CONFIG_GROUPS

      == Examples ==

        giga data=kitti data.root=/data/kitti data.sequence=07         KITTI odometry 07
        giga data=kitti data.root=/data/kitti depth=none map=none      tracking only, no depth model
        giga tracker/features=sift map.iterations=5                    another front end, fewer map steps
        giga +experiment=ablation_lod -m                               the paper's LoD ablation as a sweep
        giga logger=wandb                                              log to Weights & Biases (offline)

      Every key and its default: giga --cfg job (add group choices to see theirs).
      Related tools: giga-eval RUN_DIR, giga-render RUN_DIR, giga-plugins, giga-vocab.
