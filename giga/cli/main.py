"""``giga``: the Hydra application that runs one sequence (or a sweep with ``-m``).

Plugins are loaded and their config folders handed to Hydra before ``hydra.main`` parses the
command line, so plugin options are selectable and listed in Hydra's own error messages.

Exit codes: 0 completed, 1 failed (an error stopped the run; its outputs are written), 2 bad input
(config or dataset, before any frame), 3 degraded (no frame processed, or most frames lost), 130
interrupted (Ctrl-C), 143 terminated (SIGTERM, as ``docker stop``, SLURM and Kubernetes send it:
handled as Ctrl-C, so the outputs are written). In a sweep (``-m``) a job that fails or whose data
is bad (a missing sequence) ends only itself: the other jobs run, and the sweep exits with 1 (a
degraded job counts as done: its metrics.json says degraded); a config error (a missing
``data.root``) is the command's, the same in every job, and stops the sweep at once with exit 2, as
do Ctrl-C and SIGTERM.

``giga resume=RUN_DIR`` continues a run that stopped (killed, out of memory, the machine lost) from
its last checkpoint, in its own folder and with its own command line (``.hydra/overrides.yaml``).
"""

from __future__ import annotations

import contextlib
import logging
import shutil
import signal
import sys
from collections.abc import Iterator
from pathlib import Path

from hydra.errors import CompactHydraException
from omegaconf import DictConfig

from giga.cli.overrides import override_key, override_problem

log = logging.getLogger("giga")

EXIT_CODES = {"completed": 0, "failed": 1, "bad_input": 2, "degraded": 3, "interrupted": 130}
EXIT_INTERRUPTED = EXIT_CODES["interrupted"]  # Ctrl-C, as a shell reports SIGINT
EXIT_TERMINATED = 143  # SIGTERM, as a shell reports it
SPILL_DIR = "spill"  # what left memory (keyframes' depth, map pages), kept with a checkpoint until the run completes


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the main thread is, so that the run stops as it does on Ctrl-C."""


class JobFailed(CompactHydraException):
    """A job of a sweep that did not complete. An exception, not ``sys.exit``: Hydra's launchers record
    it and run the sweep's other jobs (the sweep then ends with exit code 1 and this one line; Optuna
    marks the trial failed)."""


def _end(code: int, reason: str) -> None:
    """Exit with ``code``; in a sweep, end only this job (Ctrl-C and SIGTERM still stop the sweep)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    sweeping = HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN
    if sweeping and code not in (EXIT_INTERRUPTED, EXIT_TERMINATED):
        raise JobFailed(f"a job of the sweep ended with exit code {code}: {reason}") from None
    sys.exit(code)


def _terminate(signum, frame) -> None:
    raise Terminated("SIGTERM")


@contextlib.contextmanager
def _outputs_first() -> Iterator[None]:
    """A SIGTERM while the outputs are written lets them finish (the frames are done; what is left is
    writing them down); a second one stops at once, as the first does during the run."""

    def finish(signum, frame) -> None:
        log.warning("SIGTERM while the outputs are written: finishing them first (another SIGTERM stops now)")
        signal.signal(signal.SIGTERM, _terminate)

    previous = signal.signal(signal.SIGTERM, finish)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def exit_code(status: str) -> int:
    """The process exit code of a run's ``status`` (metrics.json)."""
    return EXIT_CODES[status]


def run(cfg: DictConfig) -> dict:
    """Build everything from ``cfg``, run the sequence, write the run folder; return the metrics."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from giga.build import build_components, check_config, check_requirements, instantiate
    from giga.callbacks.configured import check_callbacks, configured_callbacks
    from giga.callbacks.journal import JournalCallback
    from giga.callbacks.keyframe_images import KeyframeImageCallback
    from giga.callbacks.progress import ProgressCallback
    from giga.callbacks.resources import ResourceCallback
    from giga.checkpoint import CHECKPOINT, remove_checkpoint
    from giga.eval.run_folder import claim_run_dir
    from giga.outputs import max_lost_fraction
    from giga.pipeline import Pipeline

    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    choices = dict(hydra_cfg.runtime.choices)
    check_config(cfg)
    max_lost_fraction(cfg)  # a bad value fails now, not after the run
    check_callbacks(cfg)
    dataset = instantiate(cfg.data, "data")
    keyframes = _keyframe_store(cfg, dataset, run_dir)
    plan = _checkpoint_plan(cfg, run_dir)
    map_asynchronous = _map_asynchronous(cfg)
    components, fallbacks = build_components(cfg, choices, _recompose(hydra_cfg), dataset)
    callbacks, claim, result = [], None, None
    previous_sigterm = signal.signal(signal.SIGTERM, _terminate)
    try:
        check_requirements(dataset, components, choices)
        claim = claim_run_dir(run_dir, resuming=bool(cfg.get("resume")))
        components.keep_files_in(run_dir / SPILL_DIR)
        resume = _resume_state(cfg, run_dir, plan)
        _seed(cfg.seed)
        callbacks = [ProgressCallback(len(dataset), cfg.output.progress),
                     JournalCallback(run_dir, getattr(dataset, "intrinsics", None)),
                     ResourceCallback(run_dir, cfg.output.resources_every)]
        if cfg.output.keyframe_images:
            callbacks.append(KeyframeImageCallback(run_dir))
        sweep = Path(hydra_cfg.sweep.dir).name if hydra_cfg.mode == RunMode.MULTIRUN else None  # its jobs: one group
        callbacks += configured_callbacks(cfg, run_dir, _plain_config(cfg), sweep)
        settings = cfg.pipeline
        pipeline = Pipeline(components, callbacks, settings.window_recent, settings.window_random, cfg.seed,
                            heldout_every=settings.heldout_every, checkpoint=plan,
                            map_asynchronous=map_asynchronous, map_max_behind=settings.map_max_behind)
        log.info("giga: %d frames of %s -> %s", len(dataset), choices.get("data"), run_dir)
        if resume is not None:
            log.info("resuming from %s: frames %d-%d are done", run_dir / CHECKPOINT, 0, resume["next_index"] - 1)
        for f in fallbacks:
            log.warning("FALLBACK %s=%s -> %s=%s: %s", f.group, f.requested, f.group, f.used, f.reason)
        frames = dataset if resume is None else dataset.frames(resume["next_index"])
        result = pipeline.run(frames, keyframes, resume=resume, dataset=dataset)
        with _outputs_first():
            metrics = _write_outputs(run_dir, result, dataset, components, fallbacks, cfg)
        for cb in pipeline.callbacks:  # those still on: one that failed during the run was switched off
            _quietly(cb.on_metrics, metrics)
    finally:
        for cb in callbacks:
            _quietly(cb.close)
        for cb in callbacks:  # a viewer keeps serving the final state until Ctrl-C
            _quietly(cb.linger)
        components.close()
        if hasattr(dataset, "close"):
            dataset.close()
        if (result is not None and result.completed) or not (run_dir / CHECKPOINT).is_file():
            remove_checkpoint(run_dir / CHECKPOINT)  # nothing left to resume
            shutil.rmtree(run_dir / SPILL_DIR, ignore_errors=True)
        if claim is not None and result is None:  # a run that never started leaves the metrics as they were
            claim.abandon()
        elif claim is not None:
            claim.release()
        signal.signal(signal.SIGTERM, previous_sigterm)
    code = exit_code(metrics["status"])
    if result.interrupted and result.error.startswith(Terminated.__name__):
        code = EXIT_TERMINATED
    if metrics["status"] == "degraded" and hydra_cfg.mode == RunMode.MULTIRUN:
        code = 0  # one degraded job must not end the sweep's other jobs: its metrics.json says degraded
    _summary(metrics, run_dir, code)
    if code == EXIT_INTERRUPTED:
        raise KeyboardInterrupt  # as Ctrl-C ends any program (a sweep stops too)
    if result.interrupted:
        log.error("the run was interrupted (%s); what was computed is in %s", result.error, run_dir)
    elif not result.completed:
        log.error("the run failed (%s); what was computed is in %s", result.error, run_dir)
        log.debug(result.error_traceback)
    elif metrics["status"] == "degraded":
        log.error("the run is degraded: %d of %d frames lost (eval.max_lost_fraction=%s); outputs in %s",
                  metrics["n_lost"], metrics["n_frames"], cfg.eval.max_lost_fraction, run_dir)
    if code:
        _end(code, f"status {metrics['status']}, outputs in {run_dir}")
    return metrics


def _keyframe_store(cfg: DictConfig, dataset, run_dir: Path):
    """The run's keyframes: all in memory, or (``memory.resident_keyframes``) the newest few, older
    ones re-read from the dataset with their depth spilled under the run folder."""
    from giga.errors import ConfigError
    from giga.keyframe_store import KeyframeStore

    resident = cfg.memory.resident_keyframes
    if resident is None:
        return KeyframeStore()
    if resident < 1:
        raise ConfigError(f"memory.resident_keyframes must be an integer >= 1 or null (all in memory), "
                          f"got {resident!r}")
    if not callable(getattr(dataset, "frame", None)):
        log.warning("%s cannot re-read a frame by index: every keyframe stays in memory", type(dataset).__name__)
        return KeyframeStore()
    return KeyframeStore(dataset.frame, run_dir / SPILL_DIR, resident)


def _checkpoint_plan(cfg: DictConfig, run_dir: Path):
    """Where and how often the run keeps its state (``checkpoint.every_keyframes``), or None."""
    from giga.checkpoint import CHECKPOINT, CheckpointPlan
    from giga.errors import ConfigError

    every = cfg.checkpoint.every_keyframes
    if every < 0:
        raise ConfigError(f"checkpoint.every_keyframes must be an integer >= 0 (0: no checkpoints), got {every!r}")
    return CheckpointPlan(run_dir / CHECKPOINT, every, {"config": _config_text(cfg)}) if every else None


def _map_asynchronous(cfg: DictConfig) -> bool:
    """``pipeline.map_asynchronous``: ``auto`` puts the map on its own thread only where its work runs on
    a GPU. On CPU cores that tracking already keeps busy a second thread only time-slices them
    (docs/benchmarks.md, "Mapping beside tracking")."""
    from giga.device import resolve_device
    from giga.errors import ConfigError

    value, behind = cfg.pipeline.map_asynchronous, cfg.pipeline.map_max_behind
    if behind < 1:
        raise ConfigError(f"pipeline.map_max_behind must be an integer >= 1 (keyframes queued for the map), "
                          f"got {behind!r}")
    if isinstance(value, bool):
        return value
    if value != "auto":
        raise ConfigError(f"pipeline.map_asynchronous must be auto, true or false, got {value!r}")
    return resolve_device(cfg.device).type == "cuda"


def _plain_config(cfg: DictConfig) -> dict:
    """The run's resolved config as plain containers, less ``resume`` (not a setting of the run)."""
    from omegaconf import OmegaConf

    plain = OmegaConf.to_container(cfg, resolve=True)
    plain.pop("resume", None)
    return plain


def _config_text(cfg: DictConfig) -> str:
    """The run's resolved config: what a checkpoint must be continued with."""
    from omegaconf import OmegaConf

    return OmegaConf.to_yaml(OmegaConf.create(_plain_config(cfg)))


def _resume_state(cfg: DictConfig, run_dir: Path, plan) -> dict | None:
    """The checkpoint ``resume=`` continues from, checked against this run's config; None without ``resume``."""
    from giga.checkpoint import CHECKPOINT, CheckpointError, load_checkpoint

    if not cfg.get("resume"):
        return None
    if plan is None:
        raise CheckpointError("resume= needs checkpoint.every_keyframes > 0 (the run it continues kept checkpoints)")
    state = load_checkpoint(run_dir / CHECKPOINT)
    if state.get("meta", {}).get("config") != plan.meta["config"]:
        raise CheckpointError(f"{run_dir / CHECKPOINT} was written with another config than {run_dir}/.hydra's "
                              "(giga's defaults changed since?): start a new run")
    return state


def _write_outputs(run_dir: Path, result, dataset, components, fallbacks, cfg) -> dict:
    """``write_run``; a folder that cannot be written (full disk, read-only) ends the run with one
    sentence instead of a traceback, pointing at what is already on disk."""
    from giga.outputs import write_run

    try:
        return write_run(run_dir, result, dataset, components, fallbacks, cfg)
    except OSError as e:
        from giga.errors import OutputError

        raise OutputError(f"cannot write the outputs to {run_dir} ({e.strerror or e}): free space or give a "
                          f"writable hydra.run.dir; the poses of the {len(result.frames)} frames processed are "
                          "in its frames.jsonl as far as it could be written") from None


def _quietly(call, *args) -> None:
    """A callback's last call; its failure must not hide the run's outcome."""
    try:
        call(*args)
    except Exception as exc:
        log.error("%s failed while the run was ending: %s: %s", getattr(call, "__qualname__", call),
                  type(exc).__name__, exc)


def _recompose(hydra_cfg):
    """A function composing the primary config with ``group=option`` swapped in."""
    from hydra import compose
    from hydra.errors import ConfigCompositionException

    task = list(hydra_cfg.overrides.task)

    def recompose(group: str, option: str) -> DictConfig:
        """``group=option`` with the other overrides; the group's own (``group.key=...``) carry over where the
        fallback has those keys (map=hash_lod -> hash_lod_cpu keeps map.iterations=...), else they are dropped."""
        keep = [o for o in task if not o.lstrip("+~").startswith((f"{group}=", f"{group}."))]
        own = [o for o in task if o.lstrip("+~").startswith(f"{group}.")]
        name = hydra_cfg.job.config_name
        if own:
            try:
                return compose(config_name=name, overrides=[*keep, f"{group}={option}", *own])[group]
            except ConfigCompositionException:  # a key the fallback does not have (renderer.device for renderer=cpu)
                log.info("%s=%s: the overrides %s do not apply to it and are dropped", group, option, own)
        return compose(config_name=name, overrides=[*keep, f"{group}={option}"])[group]

    return recompose


def _seed(seed: int) -> None:
    import random

    import numpy as np

    random.seed(seed)
    np.random.seed(seed)
    try:
        import torch

        torch.manual_seed(seed)
    except ImportError:
        pass


def _summary(metrics: dict, run_dir: Path, code: int) -> None:
    from giga.eval.metrics_file import KEYS

    def fmt(key):  # with its unit from metrics.json's table
        v = metrics.get(key)
        return "n/a" if v is None else (f"{v:.4g}" if isinstance(v, float) else f"{v}") + KEYS[key].unit

    lines = [
        f"giga {metrics['status']} (exit {code}): {metrics['n_frames']} frames, {metrics['n_keyframes']} keyframes, "
        f"{metrics['n_loops']} loops, {fmt('fps')} frames/s, peak {fmt('peak_rss_mb')}",
        f"  lost {metrics.get('n_lost', 0)}, predicted {metrics.get('n_predicted', 0)}, "
        f"stationary {metrics.get('n_stationary', 0)} frames"
        + ("" if code == 0 else "   (exit codes: 0 completed, 1 failed, 2 bad input, 3 degraded)"),
        f"  ATE ({metrics.get('ate_alignment')}) {fmt('ate_rmse_m')}   RPE {fmt('rpe_trans_m')} / {fmt('rpe_rot_deg')}"
        f"   KITTI drift {fmt('kitti_t_err_pct')}",
        f"  PSNR {fmt('psnr')}  SSIM {fmt('ssim')}  LPIPS {fmt('lpips')}",
        "  time: " + (", ".join(f"{stage} {seconds:.1f} s" for stage, seconds in metrics.get("stage_s", {}).items())
                      or "n/a") + f" (wall {fmt('wall_s')})",
        "  components: " + ", ".join(f"{g}={_short_name(c)}" for g, c in metrics["components"].items()),
    ]
    for group, f in metrics.get("fallbacks", {}).items():
        lines.append(f"  fallback: {group}={f['requested']} -> {f['used']} ({f['reason']})")
    for key in ("trajectory_note", "eval_note", "image_metrics_note"):
        if metrics.get(key):
            lines.append(f"  {key}: {metrics[key]}")
    for message in metrics.get("callback_errors", []):
        lines.append(f"  callback switched off: {message}")
    if metrics.get("skipped_frames"):
        lines.append(f"  skipped {metrics['skipped_frames']} unreadable frames (listed in metrics.json)")
    lines.append(f"  outputs: {run_dir}")
    print("\n".join(lines), flush=True)


def _short_name(description: str | None) -> str:
    """``giga.loop.dbow.DBoWLoopDetector(8290 words)`` -> ``DBoWLoopDetector(8290 words)``."""
    if description is None:
        return "none"
    name, paren, rest = description.partition("(")
    return name.rsplit(".", 1)[-1] + paren + rest


def _app(cfg: DictConfig) -> float | None:
    """One run; the value of ``eval.objective`` in its metrics, for a sweeper that optimises it."""
    from giga.errors import ConfigError, GigaError, OutputError
    from giga.eval.run_folder import figure_of

    try:
        metrics = run(cfg)
        key = cfg.eval.objective
        if key:
            value = figure_of(metrics, key)  # a run without the figure (no ground truth) is a failed trial
            return float(value) if isinstance(value, (int, float)) else float("nan")
        return None
    except GigaError as exc:
        log.error("%s", exc)
        print(f"giga: error: {exc}", file=sys.stderr, flush=True)
        code = exit_code("failed" if isinstance(exc, OutputError) else "bad_input")
        if isinstance(exc, ConfigError):  # the command's mistake, the same in every job: the sweep stops here
            sys.exit(code)
        _end(code, str(exc))


def main() -> None:
    from giga.device import sleeping_idle_threads
    from giga.errors import GigaError

    sleeping_idle_threads()
    import hydra

    from giga.plugins.search_path import register_search_path

    register_search_path()
    _register_resolvers()
    try:
        args = _resumed_args(sys.argv[1:])
    except GigaError as exc:
        print(f"giga: error: {exc}", file=sys.stderr, flush=True)
        sys.exit(exit_code("bad_input"))
    problem = override_problem(args) or _run_dir_problem(args)
    if problem:  # before Hydra, which would write its config and log into the folder (or fail with a traceback)
        print(f"giga: error: {problem}", file=sys.stderr, flush=True)
        sys.exit(exit_code("bad_input"))
    sys.argv = [sys.argv[0], *args]
    hydra.main(version_base="1.3", config_path=None, config_name="giga")(_app)()


def _register_resolvers() -> None:
    from omegaconf import OmegaConf

    from giga.eval.run_folder import fresh_run_dir

    # cached: Hydra reads the run folder's name more than once, and it must be one folder
    OmegaConf.register_new_resolver("giga_fresh_dir", fresh_run_dir, use_cache=True, replace=True)
    OmegaConf.register_new_resolver("giga_groups", _selectable_groups, replace=True)


def _selectable_groups() -> str:
    """``--help``'s list of groups and their options: Hydra's, less the schemas the options start from."""
    from hydra.core.global_hydra import GlobalHydra

    from giga.schemas import SCHEMA_GROUP

    loader = GlobalHydra.instance().config_loader()

    def groups(parent: str = "") -> list[str]:
        out = []
        for name in loader.list_groups(parent):
            group = f"{parent}/{name}" if parent else name
            if group in ("hydra", SCHEMA_GROUP):
                continue
            out += [group] * bool(loader.get_group_options(group)) + groups(group)
        return out

    return "\n".join(f"{g}: {', '.join(sorted(loader.get_group_options(g)))}" for g in sorted(groups()))


def _resumed_args(args: list[str]) -> list[str]:
    """``resume=RUN_DIR`` stands for that run's own overrides, continued in its own folder."""
    from giga.checkpoint import CHECKPOINT
    from giga.errors import ConfigError

    given = [a for a in args if override_key(a) == "resume"]
    if not given:
        return args
    run_dir = Path(given[-1].partition("=")[2])
    others = [a for a in args if a not in given]
    if others:
        raise ConfigError(f"resume={run_dir} continues that run with its own config: give no other arguments "
                          f"(got {' '.join(others)})")
    if not (run_dir / CHECKPOINT).is_file():
        raise ConfigError(f"{run_dir} holds no {CHECKPOINT} to resume from (it completed, kept no checkpoints, or "
                          "stopped before its first): start a new run, or evaluate it with giga-eval")
    overrides = run_dir / ".hydra" / "overrides.yaml"
    try:
        import yaml

        saved = yaml.safe_load(overrides.read_text()) or []
    except (OSError, ValueError) as e:
        raise ConfigError(f"cannot read the run's command line from {overrides} ({e}): start a new run") from None
    if not isinstance(saved, list) or not all(isinstance(o, str) for o in saved):
        raise ConfigError(f"{overrides} is not a list of overrides: start a new run")
    kept = [o for o in saved if override_key(o) not in ("resume", "hydra.run.dir")]
    return [*kept, f"hydra.run.dir={run_dir}", f"resume={run_dir}"]


def _run_dir_problem(args: list[str]) -> str | None:
    """Why the run folder given on the command line cannot take this run, or None: ``hydra.run.dir``
    (or ``hydra.sweep.dir``, up to any interpolation) cannot be created, or a literal ``hydra.run.dir``
    is held by a live run or holds an earlier one (``claim_run_dir`` checks again once it is known)."""
    from giga.eval.run_folder import run_dir_problem

    for arg in args:
        key, _, value = arg.partition("=")
        key = key.lstrip("+")
        if key not in ("hydra.run.dir", "hydra.sweep.dir") or not value:
            continue
        literal = value.split("${", 1)[0]
        folder = Path(literal) if literal.endswith("/") or literal == value else Path(literal).parent
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            return f"{key}={value}: cannot create {folder} ({e.strerror or e}): give a writable folder"
        if key == "hydra.run.dir" and literal == value and "-m" not in args and "--multirun" not in args:
            return run_dir_problem(folder, resuming=any(override_key(a) == "resume" for a in args))
    return None


if __name__ == "__main__":
    main()
