"""The run's own settings: every key of giga's primary config that no component takes.

``RENAMED`` lists the keys that moved, so that a command written for an earlier giga is told where.

Typed, with their defaults and what each means written once, here; ``register_run_schema`` stores
``GigaConfig`` in Hydra's ConfigStore as the schema ``conf/giga.yaml`` starts from, so a mistyped
key or value (``pipeline.heldout_every=often``) is refused while composing, as a component's is
(``giga.schemas``). ``giga --cfg job`` prints them as a run composes them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

RUN_SCHEMA = "giga_schema"
RENAMED = {  # old key -> new key
    "mapping.window_recent": "pipeline.window_recent",
    "mapping.window_random": "pipeline.window_random",
    "mapping.asynchronous": "pipeline.map_asynchronous",
    "mapping.max_behind": "pipeline.map_max_behind",
    "eval.heldout_every": "pipeline.heldout_every",
}


@dataclass
class PipelineSettings:
    """What the pipeline does between its components (``pipeline``, ``giga.pipeline.Pipeline``'s settings)."""

    window_recent: int = 4  # recent keyframes the map optimises with each new keyframe
    window_random: int = 2  # plus this many random past keyframes
    heldout_every: int = 5  # every this many non-keyframes one is kept as a novel view (psnr_novel etc.); 0: none
    # the map on its own thread beside tracking: auto, where it runs on CUDA (on CPU cores a thread
    # does not pay); false: in the caller (reproducible with any tracker); true: always
    map_asynchronous: Any = "auto"
    map_max_behind: int = 2  # keyframes queued for the map before tracking waits for it


@dataclass
class CheckpointSettings:
    """The run's state kept for ``giga resume=RUN_DIR`` after a crash (``checkpoint``)."""

    # every this many keyframes the whole state goes to <run dir>/checkpoint.pt (removed when the
    # run completes); 0: none
    every_keyframes: int = 25


@dataclass
class MemorySettings:
    """What stays in memory over a long run (``memory``)."""

    # keyframes whose image and depth stay in memory; older ones are re-read from the dataset (their
    # depth from <run dir>/spill) when mapping, refinement or evaluation asks for them; null: all kept
    resident_keyframes: int | None = 16


@dataclass
class OutputSettings:
    """What the run folder gets beside trajectories and metrics.json (``output``)."""

    save_map: bool = True  # map.ply when the map can be saved
    keyframe_images: bool = True  # keyframe_images/: keyframes whose frame came from no image file, for giga-export
    progress: str = "auto"  # auto | rich | log | none
    resources_every: int = 100  # a line of resources.jsonl (time, CPU, memory, map size) every this many frames


@dataclass
class EvalSettings:
    """The evaluation after the run (``eval``)."""

    alignment: str = "sim3"  # ATE alignment: sim3 (the monocular default) | se3 | none
    image_metrics: bool = True  # PSNR, SSIM (and LPIPS) of the map's renders against the frames
    lpips: bool = True  # LPIPS among the image metrics (AlexNet weights from the lpips package)
    render_width: int = 480  # views are rendered this wide and upsampled bicubically for the metrics (the paper's)
    max_lost_fraction: float = 0.5  # more frames lost than this share: status degraded, exit code 3
    # the paper's table this run reproduces (giga/eval/paper_tables.yaml): giga-report sets its figures beside ours
    paper_table: str | None = None
    paper_row: str | None = None  # the row of that table, where no setting tells it
    # a metrics.json key the run returns to a sweeper that optimises it (hydra/sweeper=optuna)
    objective: str | None = None


@dataclass
class GigaConfig:
    """giga's primary config: the components (each option checked by its own schema), then the run's settings."""

    data: Any = None
    tracker: Any = None
    depth: Any = None
    map: Any = None
    renderer: Any = None
    loop: Any = None
    backend: Any = None
    logger: Any = None
    viewer: Any = None
    seed: int = 0  # of every random choice the run makes
    device: str = "auto"  # torch device of every network: auto (CUDA when present) | cpu | cuda:N
    pipeline: PipelineSettings = field(default_factory=PipelineSettings)  # the map's window, its thread, novel views
    # more callbacks beside logger and viewer, by name (giga/callbacks/configured.py):
    # +callbacks.NAME._target_=package.module.Class; callbacks.NAME=null turns one off
    callbacks: dict[str, Any] = field(default_factory=dict)
    resume: str | None = None  # a run folder: continue that run from its checkpoint
    checkpoint: CheckpointSettings = field(default_factory=CheckpointSettings)  # state kept for giga resume=RUN_DIR
    memory: MemorySettings = field(default_factory=MemorySettings)  # what stays in memory over a long run
    output: OutputSettings = field(default_factory=OutputSettings)  # what the run folder gets
    eval: EvalSettings = field(default_factory=EvalSettings)  # the evaluation after the run


def register_run_schema() -> None:
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name=RUN_SCHEMA, node=GigaConfig)
