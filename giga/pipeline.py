"""The orchestrator: one frame at a time, data flowing one way.

::

    frame -> depth.predict -> tracker.track -> FrameRecord
      if keyframe: backend.add_keyframe; loop.add_keyframe -> backend.add_loop
                   backend.optimize -> PoseUpdates -> keyframe poses
                   to the map (on its own thread, see giga.map_worker): map.insert,
                     map.apply_pose_updates, map.optimize(window, renderer)
    end of sequence: loop.drain (loops verified in the background) -> backend.add_loop, backend.optimize;
      the map's queue done; map.refine(every keyframe, renderer) (the final colour refinement)
      callbacks see every record, keyframe, loop and update
    every ``checkpoint.every_keyframes`` keyframes: the state of the run and of every component on disk

The pipeline owns the keyframes and the poses. A frame's pose is stored relative to its reference
keyframe, so when the backend moves keyframes every frame follows its own; earlier frames a tracker
re-estimates (``TrackResult.revised``) are re-placed, their keyframes as a backend moves them. Components never see
each other. A pose the tracker gets wrong (non-finite, or a rotation that is not one) is replaced by
a constant-velocity prediction and the frame flagged lost; a failure mid-sequence stops the loop but
returns what was computed, for the caller to write out. A run continued from a checkpoint
(``run(..., resume=state)``) goes on from the frame after it as the uninterrupted run would.
"""

from __future__ import annotations

import contextlib
import logging
import random
import sys
import time
import traceback
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from giga.callbacks.base import Callback
from giga.checkpoint import Appended, CheckpointError, CheckpointPlan, CheckpointWriter, Stateful
from giga.geometry import inverse, is_finite_pose, pose_problem, project_to_se3, relative, se3_exp, se3_log
from giga.interfaces import INTERFACES, Backend, DepthModel, LoopDetector, MapRepresentation, Renderer, Tracker
from giga.keyframe_store import KeyframeStore, OnDemand
from giga.map_worker import Corrections, KeyframeWork, Mapped, MapWorker
from giga.run_settings import PipelineSettings
from giga.types import Camera, Frame, Gaussians, Keyframe, LoopCandidate, PoseUpdates, TrackingContext, TrackResult

log = logging.getLogger(__name__)


@dataclass
class Components:
    """The six components of a run; None where the config group is ``none``."""

    tracker: Tracker
    depth: DepthModel | None = None
    map: MapRepresentation | None = None
    renderer: Renderer | None = None
    loop: LoopDetector | None = None
    backend: Backend | None = None

    def items(self) -> list[tuple[str, Any]]:
        return [(g, getattr(self, g)) for g in INTERFACES]

    def describe(self) -> dict[str, str | None]:
        return {group: (c.describe() if c is not None else None) for group, c in self.items()}

    def keep_files_in(self, folder: Path) -> None:
        """Each component's files under ``folder``/<group> (``Component.keep_files_in``)."""
        for group, component in self.items():
            if component is not None:
                component.keep_files_in(folder / group)

    def close(self) -> None:
        for group, component in self.items():
            if component is None:
                continue
            try:
                component.close()
            except Exception:  # closing must not hide the run's own outcome
                log.exception("closing %s failed", group)


@dataclass(frozen=True)
class FrameRecord:
    """What the pipeline keeps of each processed frame."""

    index: int
    timestamp: float
    keyframe_id: int  # reference keyframe (the frame's own id when it is a keyframe)
    is_keyframe: bool
    ref_T_cam: np.ndarray  # [4, 4] pose relative to the reference keyframe
    gt_pose: np.ndarray | None
    tracking_lost: bool
    diagnostics: dict
    source: str = ""  # the image file it came from


@dataclass
class RunResult:
    """Everything a run produced, complete or not."""

    frames: list[FrameRecord] = field(default_factory=list)
    keyframes: KeyframeStore = field(default_factory=KeyframeStore)  # rebuilt on demand, with current poses
    loops: list[LoopCandidate] = field(default_factory=list)
    map_stats: list[dict] = field(default_factory=list)  # per keyframe, after its mapping step
    heldout: list[int] = field(default_factory=list)  # positions in ``frames`` of the novel views
    wall_s: float = 0.0
    error: str | None = None  # set when the run stopped early
    error_traceback: str | None = None
    interrupted: bool = False
    callback_errors: list[str] = field(default_factory=list)  # callbacks switched off by their own error
    stage_s: dict[str, float] = field(default_factory=dict)  # seconds spent in each stage (depth, tracking, ...)

    def posed_keyframes(self) -> Sequence[Keyframe]:
        """Every keyframe with its current pose, each rebuilt when asked for."""
        return OnDemand(len(self.keyframes), self.keyframes.posed)

    @property
    def completed(self) -> bool:
        return self.error is None

    def poses(self) -> np.ndarray:
        """[N, 4, 4] world_T_cam of every processed frame, following optimised keyframes."""
        if not self.frames:
            return np.zeros((0, 4, 4))
        return np.stack([self.keyframes.pose(r.keyframe_id) @ r.ref_T_cam for r in self.frames])

    def timestamps(self) -> np.ndarray:
        return np.array([r.timestamp for r in self.frames], dtype=np.float64)

    def keyframe_mask(self) -> np.ndarray:
        return np.array([r.is_keyframe for r in self.frames], dtype=bool)

    def heldout_views(self) -> Sequence[tuple[Frame, np.ndarray]]:
        """(frame, current pose) of every held-out non-keyframe, each frame re-read when asked for."""
        poses = self.poses()

        def view(k: int) -> tuple[Frame, np.ndarray]:
            i = self.heldout[k]
            return self.keyframes.view(self.frames[i].index), poses[i]

        return OnDemand(len(self.heldout), view)

    def gt_poses(self) -> np.ndarray | None:
        if not self.frames or any(r.gt_pose is None for r in self.frames):
            return None
        return np.stack([r.gt_pose for r in self.frames])


class Pipeline:
    """Runs one sequence through the components. Build once, call ``run`` once.

    ``map_asynchronous`` puts the map's work on its own thread (``giga.map_worker``), at most
    ``map_max_behind`` keyframes behind tracking; by default it runs in the caller, in order.
    """

    def __init__(
        self,
        components: Components,
        callbacks: Sequence[Callback] = (),
        window_recent: int = PipelineSettings.window_recent,
        window_random: int = PipelineSettings.window_random,
        seed: int = 0,
        heldout_every: int = PipelineSettings.heldout_every,
        checkpoint: CheckpointPlan | None = None,
        map_asynchronous: bool = False,
        map_max_behind: int = PipelineSettings.map_max_behind,
    ):
        if window_recent < 1 or window_random < 0:
            raise ValueError("pipeline.window_recent must be >= 1 and pipeline.window_random >= 0")
        if heldout_every < 0:
            raise ValueError("pipeline.heldout_every must be >= 0 (0 keeps no novel views)")
        self.heldout_every = heldout_every
        self.c = components
        self.callbacks = list(callbacks)
        self.window_recent = window_recent
        self.window_random = window_random
        self.rng = random.Random(seed)
        self.checkpoint = checkpoint if checkpoint is not None and self._can_checkpoint() else None
        self._checkpoints = None if self.checkpoint is None else CheckpointWriter(self.checkpoint.path)
        self._mapper = None if components.map is None else MapWorker(components.map, components.renderer,
                                                                     map_asynchronous, map_max_behind)
        self._corrections: list[PoseUpdates] = []  # the backend's, not yet sent to the map
        self._dataset: Stateful | None = None  # the frames' source, saved with the checkpoints (run)

    def _can_checkpoint(self) -> bool:
        for group, component in self.c.items():
            if group in self._STATELESS or component is None or isinstance(component, Stateful):
                continue
            log.warning("no checkpoints in this run: %s=%s cannot save its state (it is not giga.checkpoint.Stateful)",
                        group, component.describe())
            return False
        return True

    _STATELESS = ("depth", "renderer")  # by contract they keep nothing between calls
    _RESULT_STATE = ("loops", "heldout", "stage_s")  # as they are; frames, figures and time below

    def run(self, frames, keyframes: KeyframeStore | None = None, resume: dict | None = None,
            dataset: Stateful | None = None) -> RunResult:
        """Process every frame of ``frames`` (any iterable of ``Frame``), keeping the keyframes in
        ``keyframes`` (a store that re-reads old keyframes from the dataset; default: all in memory).
        With ``resume`` (a loaded checkpoint), the run goes on from it: ``frames`` then start at the
        checkpoint's ``next_index``. ``dataset``, the frames' source, is saved with the checkpoints
        (what it skipped so far)."""
        result = RunResult(keyframes=keyframes if keyframes is not None else KeyframeStore())
        self._dataset = dataset
        self._non_keyframes = 0
        if resume is not None:
            self._restore(resume, result)
        self._started = time.perf_counter() - result.wall_s  # a resumed run's clock goes on
        self._emit("on_run_start", result)
        hooks = self._map_hooks()
        if hooks:  # for callbacks that show the map as it grows, from their own threads
            self._emit("watch_map", result, hooks["render"], hooks["gaussians"])
        try:
            for frame in _read(frames, result):
                self._step(frame, result)
            if self.c.loop is not None:  # loops still being verified in the background
                with _timed(result, "loop"):
                    drained = self.c.loop.drain()
                self._loops(drained, result)
                self._optimize(result)
            self._send_to_map(Corrections(tuple(self._corrections)), result)
            self._settle_map(result, "map_catch_up")  # how far behind the last frame the map was
            self._refine(result)
        except BaseException as exc:  # keep what was computed; the caller writes it out
            result.error = f"{type(exc).__name__}: {exc}"
            result.error_traceback = traceback.format_exc()
            result.interrupted = not isinstance(exc, Exception)  # Ctrl-C: the caller exits 130
            log.error("run stopped after %d frames: %s", len(result.frames), result.error)
        finally:
            if self._mapper is not None:  # a stopped run drops the keyframes queued for the map
                self._collect(self._mapper.close(cancel=result.error is not None), result)
            result.wall_s = time.perf_counter() - self._started
            self._emit("on_run_end", result)
        return result

    # -- one frame -------------------------------------------------------------------------
    def _step(self, frame: Frame, result: RunResult) -> None:
        with _timed(result, "depth"):
            depth = self.c.depth.predict(frame) if self.c.depth is not None else None
        context = self._context(result)
        with _timed(result, "tracking"):
            track = self.c.tracker.track(frame, depth, context)
        problem = pose_problem(track.pose)
        if problem is None:
            # Within tolerance but not exactly rigid: stored as the nearest SE(3) pose, because the
            # inverse of a slightly skewed keyframe pose (ref_T_cam, then the next previous_pose)
            # triples the skew at every keyframe until the pose is garbage (1e-6 to 1e-3 in 6 keyframes).
            track = replace(track, pose=project_to_se3(track.pose))
        else:
            track = self._predicted(track, problem, frame, result)
        self._revise(track.revised, result)
        is_keyframe = track.is_keyframe or not result.keyframes
        if is_keyframe:
            kf = Keyframe(id=len(result.keyframes), frame=frame, pose=track.pose, depth=depth, track=track)
            result.keyframes.append(kf)
            ref_id, ref_T_cam = kf.id, np.eye(4)
        else:
            ref_id = len(result.keyframes) - 1
            ref_T_cam = inverse(result.keyframes.pose(ref_id)) @ track.pose
        record = FrameRecord(
            index=frame.index,
            timestamp=frame.timestamp,
            keyframe_id=ref_id,
            is_keyframe=is_keyframe,
            ref_T_cam=ref_T_cam,
            gt_pose=frame.gt_pose,
            tracking_lost=track.tracking_lost,
            diagnostics=dict(track.diagnostics),
            source=frame.source,
        )
        result.frames.append(record)
        if not track.tracking_lost:
            self._bridge_lost_frames(result)
        if not is_keyframe and self._keep_heldout():
            result.heldout.append(len(result.frames) - 1)
            result.keyframes.keep_view(frame)
        if is_keyframe:
            self._keyframe(result.keyframes[-1], result)
        self._emit("on_frame", result, record)
        if is_keyframe and self.checkpoint is not None and len(result.keyframes) % self.checkpoint.every_keyframes == 0:
            self._save_checkpoint(result, next_index=frame.index + 1)

    def _bridge_lost_frames(self, result: RunResult) -> None:
        """Re-place the lost frames just before this tracked one on the geodesic between the tracked
        frames around them: once tracking is back, where the camera went during the gap is known
        at both ends, and the constant-velocity guesses made during it are replaced."""
        end = len(result.frames) - 1
        start = end - 1
        while start >= 0 and result.frames[start].tracking_lost:
            start -= 1
        if start < 0 or start == end - 1:
            return
        before, after = self._frame_pose(result, start), self._frame_pose(result, end)
        step = se3_log(relative(before, after))
        for i in range(start + 1, end):
            record = result.frames[i]
            pose = before @ se3_exp(step * (i - start) / (end - start))
            ref_T_cam = inverse(result.keyframes.pose(record.keyframe_id)) @ pose
            result.frames[i] = replace(record, ref_T_cam=ref_T_cam, diagnostics={**record.diagnostics,
                                                                                  "bridged": True})
        self._emit("on_frames_revised", result, result.frames[start + 1:end])

    def _revise(self, revised: Mapping[int, np.ndarray], result: RunResult) -> None:
        """Earlier frames the tracker re-estimated (``TrackResult.revised``, its smoother). A keyframe
        moves as a backend's correction moves it, the map and the frames stored relative to it
        following, unless a backend owns the keyframes' poses; every other frame moves on its own."""
        if not revised:
            return
        bad = [i for i, pose in revised.items() if pose_problem(pose) is not None]
        if bad:
            log.warning("%s revised frame(s) %s to invalid poses: revision dropped", self.c.tracker.describe(), bad[:5])
            return
        where, oldest = {}, min(revised)  # frame index -> position in result.frames, searched from the newest
        for k in range(len(result.frames) - 1, -1, -1):
            if len(where) == len(revised) or result.frames[k].index < oldest:
                break
            if result.frames[k].index in revised:
                where[result.frames[k].index] = k
        keyframes = {result.frames[k].keyframe_id: revised[i] for i, k in where.items() if result.frames[k].is_keyframe}
        if keyframes and self.c.backend is None:
            ids = tuple(sorted(keyframes))
            self._apply(PoseUpdates(ids, np.stack([result.keyframes.pose(i) for i in ids]),
                                    np.stack([keyframes[i] for i in ids])), result)
        records = []
        for i, k in sorted(where.items()):
            record = result.frames[k]
            if not record.is_keyframe:
                ref_T_cam = inverse(result.keyframes.pose(record.keyframe_id)) @ revised[i]
                result.frames[k] = record = replace(record, ref_T_cam=ref_T_cam)
            if not record.is_keyframe or self.c.backend is None:
                records.append(record)
        if records:
            self._emit("on_frames_revised", result, records)

    def _predicted(self, track: TrackResult, problem: str, frame: Frame, result: RunResult) -> TrackResult:
        """The tracker's answer with its unusable pose replaced by a prediction, flagged lost.

        A predicted frame never starts a keyframe (except the very first frame, which must) and
        carries no landmarks: the map and the backend see only poses the tracker stands behind.
        """
        finite = bool(np.all(np.isfinite(np.asarray(track.pose, dtype=np.float64))))
        reason = f"invalid pose from tracker: {problem}" if finite else "non-finite pose from tracker"
        log.warning("frame %d: %s (%s); predicting its pose from the previous motion", frame.index, reason,
                    self.c.tracker.describe())
        diagnostics = dict(track.diagnostics)
        if "reason" in diagnostics:  # the tracker's own reason stays beside ours
            diagnostics["tracker_reason"] = diagnostics["reason"]
        diagnostics.update(predicted=True, reason=reason)
        return TrackResult(pose=self._prediction(result), is_keyframe=not result.keyframes, tracking_lost=True,
                           diagnostics=diagnostics)

    def _prediction(self, result: RunResult) -> np.ndarray:
        """[4, 4] constant velocity: the previous pose moved by the last inter-frame motion.

        The previous pose alone after one frame, identity before any. Stored poses are all rigid
        (tracked or themselves predicted), so the last motion is finite.
        """
        if not result.frames:
            return np.eye(4)
        previous = self._frame_pose(result, -1)
        if len(result.frames) < 2:
            return previous
        return project_to_se3(previous @ relative(self._frame_pose(result, -2), previous))

    @staticmethod
    def _frame_pose(result: RunResult, i: int) -> np.ndarray:
        """[4, 4] current world_T_cam of ``result.frames[i]``, following its optimised keyframe."""
        record = result.frames[i]
        return result.keyframes.pose(record.keyframe_id) @ record.ref_T_cam

    def _keep_heldout(self) -> bool:
        """Every ``heldout_every``-th non-keyframe is kept for novel-view evaluation (maps only)."""
        self._non_keyframes += 1
        return bool(self.heldout_every) and self.c.map is not None and self._non_keyframes % self.heldout_every == 0

    def _context(self, result: RunResult) -> TrackingContext:
        if not result.frames:
            return TrackingContext(**self._map_hooks())
        kf_pose = result.keyframes.pose(-1)
        return TrackingContext(
            previous_pose=self._frame_pose(result, -1),
            keyframe_pose=kf_pose,
            keyframe_index=result.keyframes.frame_index(-1),
            **self._map_hooks(),
        )

    def _map_hooks(self) -> dict[str, Any]:
        """The context's map hooks (``render``, ``gaussians``, ``rasterize``); empty without a map."""
        if self._mapper is None or self.c.renderer is None:
            return {}
        mapper, r = self._mapper, self.c.renderer

        def render(pose: np.ndarray, intrinsics):
            camera = Camera(pose, intrinsics)
            with mapper.reading() as m:
                return r.render(m.gaussians_for(camera), camera)

        def gaussians(pose: np.ndarray, intrinsics):
            with mapper.reading() as m:  # a copy: the map's next step changes its tensors in place
                return _detached(m.gaussians_for(Camera(pose, intrinsics)))

        return {"render": render, "gaussians": gaussians, "rasterize": r.render}

    # -- one keyframe ----------------------------------------------------------------------
    def _keyframe(self, kf: Keyframe, result: RunResult) -> None:
        self._emit("on_keyframe", result, kf)
        if self.c.backend is not None:
            self.c.backend.add_keyframe(kf)
        if self.c.loop is not None:
            with _timed(result, "loop"):
                candidates = self.c.loop.add_keyframe(kf)
            self._loops(candidates, result)
        self._optimize(result)
        window = tuple(self._window(result)) if self._mapper is not None and self.c.renderer is not None else ()
        self._send_to_map(KeyframeWork(kf, tuple(self._corrections), window), result)

    # -- the map's queue ---------------------------------------------------------------------------
    def _send_to_map(self, work: KeyframeWork | Corrections, result: RunResult) -> None:
        self._corrections = []
        if self._mapper is None or (isinstance(work, Corrections) and not work.updates):
            return
        with self._waiting(result, "mapping_wait"):
            done = self._mapper.send(work)
        self._collect(done, result)

    def _settle_map(self, result: RunResult, stage: str = "mapping_wait") -> None:
        if self._mapper is not None:
            with self._waiting(result, stage):
                done = self._mapper.settle()
            self._collect(done, result)

    def _waiting(self, result: RunResult, stage: str) -> contextlib.AbstractContextManager:
        """Time tracking spends waiting for the map's thread (inline, that time is ``mapping``)."""
        return _timed(result, stage) if self._mapper.asynchronous else contextlib.nullcontext()

    @staticmethod
    def _collect(done: list[Mapped], result: RunResult) -> None:
        for step in done:
            result.stage_s["mapping"] = result.stage_s.get("mapping", 0.0) + step.seconds
            if step.stats is not None:
                result.map_stats.append(step.stats)

    def _refine(self, result: RunResult) -> None:
        if self.c.map is None or self.c.renderer is None or not result.keyframes:
            return
        with _timed(result, "refine"):
            figures = self.c.map.refine(result.posed_keyframes(), self.c.renderer)
        if figures:  # the last mapping step's figures stay; the refinement's come beside them
            log.info("final refinement done in %.0f s", result.stage_s["refine"])
            last = result.map_stats[-1] if result.map_stats else {"keyframe": len(result.keyframes) - 1}
            result.map_stats.append({**last, **self.c.map.stats(), **{f"refine_{k}": v for k, v in figures.items()}})

    def _loops(self, candidates: list[LoopCandidate], result: RunResult) -> None:
        for candidate in candidates:
            result.loops.append(candidate)
            self._emit("on_loop", result, candidate)
            if self.c.backend is not None:
                self.c.backend.add_loop(candidate)

    def _optimize(self, result: RunResult) -> None:
        if self.c.backend is not None:
            with _timed(result, "backend"):
                updates = self.c.backend.optimize()
            if updates is not None and len(updates):
                self._apply(updates, result)

    def _apply(self, updates: PoseUpdates, result: RunResult) -> None:
        bad = [kf_id for kf_id, pose in zip(updates.keyframe_ids, updates.new_poses, strict=True)
               if not is_finite_pose(pose)]
        if bad:  # one solution is a whole: applying the rest of it would tear the graph apart
            log.warning("%s returned a non-finite pose for keyframe(s) %s: update of %d keyframes dropped",
                        self.c.backend.describe(), bad[:5], len(updates))
            return
        for kf_id, pose in zip(updates.keyframe_ids, updates.new_poses, strict=True):
            result.keyframes.set_pose(kf_id, pose)
        self._corrections.append(updates)  # the map applies them in order with its next message
        self._emit("on_pose_updates", result, updates)

    def _window(self, result: RunResult) -> list[Keyframe]:
        """The newest keyframes plus a few random older ones, with their current poses."""
        kfs = result.keyframes
        recent = list(range(max(0, len(kfs) - self.window_recent), len(kfs)))
        older = range(0, recent[0])
        picked = self.rng.sample(older, min(self.window_random, len(older)))
        return [result.keyframes.posed(i) for i in sorted(picked) + recent]

    # -- checkpoints -----------------------------------------------------------------------------
    def state(self, result: RunResult, next_index: int) -> dict:
        """Everything needed to go on from frame ``next_index`` as if the run had not stopped."""
        settled = _settled(result.frames)  # the lost frames after the last tracked one are re-placed later
        return {
            "next_index": next_index,
            "meta": dict(self.checkpoint.meta) if self.checkpoint is not None else {},
            "pipeline": {"non_keyframes": self._non_keyframes, "rng": self.rng},
            "result": {**{name: getattr(result, name) for name in self._RESULT_STATE},
                       "map_stats": Appended(result.map_stats),
                       "frames": Appended(result.frames[:settled]),
                       "frames_to_settle": result.frames[settled:],
                       "wall_s": time.perf_counter() - self._started},
            "keyframes": result.keyframes.state_dict(),
            "components": {group: c.state_dict() for group, c in self.c.items() if isinstance(c, Stateful)},
            "global_rng": _global_rng_state(),
            "dataset": None if self._dataset is None else self._dataset.state_dict(),
        }

    def _save_checkpoint(self, result: RunResult, next_index: int) -> None:
        """Like a callback, a checkpoint that cannot be written (a full disk) only switches checkpoints
        off: the run goes on, and the last checkpoint written stays whole."""
        self._settle_map(result)  # the map's state is that of every keyframe so far
        try:
            with _timed(result, "checkpoint"):
                self._checkpoints.save(self.state(result, next_index))
        except Exception as exc:
            message = f"checkpoint {self.checkpoint.path} failed ({type(exc).__name__}: {exc}); "
            message += "checkpoints switched off"
            log.error("%s", message)
            result.callback_errors.append(message)
            self.checkpoint = None

    def _restore(self, state: dict, result: RunResult) -> None:
        for group, component in self.c.items():
            if not isinstance(component, Stateful):
                continue
            if group not in state["components"]:
                raise CheckpointError(f"the checkpoint holds no {group} (it was written without one): resume with "
                                      "the config that wrote it")
            component.load_state_dict(state["components"][group])
        result.keyframes.load_state_dict(state["keyframes"])
        for name in self._RESULT_STATE:
            setattr(result, name, state["result"][name])
        result.frames = [*state["result"]["frames"], *state["result"]["frames_to_settle"]]
        result.map_stats = state["result"]["map_stats"]
        result.wall_s = state["result"]["wall_s"]
        self._non_keyframes, self.rng = state["pipeline"]["non_keyframes"], state["pipeline"]["rng"]
        _set_global_rng_state(state["global_rng"])
        if self._dataset is not None and state["dataset"] is not None:
            self._dataset.load_state_dict(state["dataset"])
        if self.c.map is not None and self.c.renderer is not None:
            # A map is handed the renderer by optimize, and its next insert needs it (before the
            # map's thread starts).
            self.c.map.optimize([], self.c.renderer)

    def _emit(self, event: str, *args) -> None:
        """Call ``event`` on every callback. A callback that raises is switched off, with one line in the
        log and in ``result.callback_errors``: watching a run (a full disk under frames.jsonl, a
        logger's lost connection) must never stop it, nor the other callbacks."""
        for callback in list(self.callbacks):
            try:
                getattr(callback, event)(*args)
            except Exception as exc:
                self.callbacks.remove(callback)
                message = f"{type(callback).__name__}.{event} failed ({type(exc).__name__}: {exc}); switched off"
                log.error("%s", message)
                args[0].callback_errors.append(message)


@contextlib.contextmanager
def _timed(result: RunResult, stage: str) -> Iterator[None]:
    """Add the block's wall time to ``result.stage_s[stage]`` (where a run's time goes, in metrics.json)."""
    start = time.perf_counter()
    try:
        yield
    finally:
        result.stage_s[stage] = result.stage_s.get(stage, 0.0) + time.perf_counter() - start


def _settled(frames: Sequence[FrameRecord]) -> int:
    """How many of ``frames`` will not change: those up to the last one tracked."""
    n = len(frames)
    while n and frames[n - 1].tracking_lost:
        n -= 1
    return n


def _read(frames, result: RunResult) -> Iterator[Frame]:
    """``frames``, the time taken to read (or make) each counted as the ``reading`` stage."""
    frames = iter(frames)
    while True:
        with _timed(result, "reading"):
            frame = next(frames, None)
        if frame is None:
            return
        yield frame


def _detached(g: Gaussians) -> Gaussians:
    return Gaussians(**{f.name: getattr(g, f.name).detach().clone() for f in fields(g)})


def _global_rng_state() -> dict:
    state = {"python": random.getstate(), "numpy": np.random.get_state()}
    torch = sys.modules.get("torch")
    if torch is not None:
        state["torch"] = torch.get_rng_state()
    return state


def _set_global_rng_state(state: dict) -> None:
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    if "torch" in state:
        import torch

        torch.set_rng_state(state["torch"])
