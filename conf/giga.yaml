# giga: the GigaSLAM pipeline. Pick components by group: `giga data=kitti tracker=gt map=none`.
# Groups: data, tracker, depth, map, renderer, loop, backend, logger, viewer (+experiment=NAME); the
# settings of an option: giga-plugins --settings GROUP/OPTION; every key as a run composes it: giga --cfg job.
defaults:
  - giga_schema          # the run's own settings, their defaults and meanings: giga/run_settings.py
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

      ${giga_groups:}

      == Examples ==

        giga data=kitti data.root=/data/kitti data.sequence=07         KITTI odometry 07
        giga data=kitti data.root=/data/kitti depth=none map=none      tracking only, no depth model
        giga tracker/features=sift map.iterations=5                    another front end, fewer map steps
        giga +experiment=ablation_lod -m                               the paper's LoD ablation as a sweep
        giga logger=wandb                                              log to Weights & Biases (offline)

      Every key and its default: giga --cfg job (add group choices to see theirs).
      Related tools: giga-eval RUN_DIR, giga-render RUN_DIR, giga-plugins, giga-vocab.
