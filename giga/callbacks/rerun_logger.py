"""``logger=rerun``: the run on rerun's timeline, saved to ``RUN_DIR/run.rrd`` and streamed to a viewer.

Open the file with ``rerun RUN_DIR/run.rrd`` (the viewer ships with ``pip install rerun-sdk``), or
watch live: start ``rerun`` and run with ``logger.connect=rerun+http://127.0.0.1:9876/proxy`` (or
``logger.spawn=true`` on a machine with a display). On the ``frame`` timeline (and ``time``, the
frames' timestamps):

- ``world/camera``: every frame's pose, its pinhole camera, and at each keyframe its image
  (``world/camera/image``, at most ``image_width`` pixels wide) and depth (``world/camera/depth``);
- ``world/trajectory/estimate`` and ``.../ground_truth``: the keyframes' path so far, current poses
  (loop corrections applied), and the true path in the dataset's frame (KITTI's is the first camera,
  as giga's world is; a monocular run without depth has its own scale); ``world/keyframes``: their
  positions;
- ``world/landmarks``: the newest keyframe's tracked points, in the world; ``world/map``: the final
  map's splat centres in their colours, once the run has written ``map.ply``;
- ``world/loops``: a segment between the two keyframes of each loop closure;
- ``tracking/*`` (``lost``, and the tracker's own figures) and ``run/*`` (keyframes, loops) every
  frame; ``map/*``, the map's latest figures, at each keyframe.

The paths are re-sent whole, so they are sent less often as they grow (about ``PATH_SENDS`` times in
a run's life, and whenever a loop closure moves them): a long drive's recording grows linearly.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np

from giga.callbacks.base import Callback
from giga.errors import ComponentUnavailable, ConfigError
from giga.geometry import transform_points

RECORDING = "run.rrd"  # in the run folder
PATH_SENDS = 500  # the keyframe path is re-sent every len(keyframes) // PATH_SENDS keyframes (at least every one)


class RerunLogger(Callback):
    def __init__(
        self,
        save: bool = True,  # write RUN_DIR/run.rrd
        connect: str | None = None,  # a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy (start it with `rerun`)
        spawn: bool = False,  # start a native viewer (needs a display)
        image_width: int = 480,  # keyframe images and depth are sent at most this wide
        max_map_points: int = 200_000,  # the final map's most opaque splat centres (0: the map is not sent)
        group: str | None = None,  # rerun's application id; null: giga, or a sweep's folder name for its jobs
        dir: str | None = None,  # the run folder, where run.rrd is written and map.ply read; the run sets it
        run_config: dict[str, Any] | None = None,  # the resolved config, logged as a document; the run sets it
    ):
        try:
            import rerun
        except ImportError as exc:
            raise ComponentUnavailable("logger=rerun needs the rerun-sdk package: pip install 'giga-slam[rerun]'") \
                from exc
        if image_width < 1 or max_map_points < 0:
            raise ConfigError("logger.image_width must be >= 1 and logger.max_map_points >= 0")
        if not (save or connect or spawn):
            raise ConfigError("logger=rerun with save, connect and spawn all off records nothing: turn one on")
        if save and not dir:
            raise ConfigError("logger.save=true needs the run folder (logger.dir)")
        self._rr = rerun
        self.save, self.connect, self.spawn = save, connect, spawn
        self.image_width, self.max_map_points = image_width, max_map_points
        self.dir = Path(dir) if dir else None
        self.application = group or "giga"
        self.name = self.dir.name if self.dir else "giga"
        self.run_config = run_config
        self.rec = None
        self._gt: list[np.ndarray] = []  # true positions of the keyframes, when known

    # -- set-up ---------------------------------------------------------------------------------
    def on_run_start(self, result) -> None:
        rr = self._rr
        self.rec = rr.RecordingStream(self.application, recording_id=self.name)
        sinks = []
        if self.save:
            self.dir.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(str(self.dir / RECORDING)))
        if self.connect:
            sinks.append(rr.GrpcSink(self.connect))
        if sinks:
            self.rec.set_sinks(*sinks)
        if self.spawn:
            self.rec.spawn(connect=not sinks)
        self.rec.log("world", rr.ViewCoordinates.RDF, static=True)  # giga's world: the first OpenCV camera
        if self.run_config is not None:
            import yaml

            self.rec.log("config", rr.TextDocument(yaml.safe_dump(self.run_config, sort_keys=False)), static=True)

    def _at(self, index: int, timestamp: float) -> None:
        self.rec.set_time("frame", sequence=int(index))
        self.rec.set_time("time", duration=float(timestamp))

    # -- events -----------------------------------------------------------------------------------
    def on_keyframe(self, result, keyframe) -> None:
        rr, frame = self._rr, keyframe.frame
        self._at(frame.index, frame.timestamp)
        K = frame.intrinsics
        scale = min(1.0, self.image_width / frame.width)
        size = (max(1, round(frame.width * scale)), max(1, round(frame.height * scale)))
        self.rec.log("world/camera", rr.Pinhole(focal_length=[K.fx * scale, K.fy * scale],
                                                principal_point=[K.cx * scale, K.cy * scale],
                                                resolution=list(size), image_plane_distance=1.0))
        image = frame.image if scale == 1.0 else cv2.resize(frame.image, size, interpolation=cv2.INTER_AREA)
        self.rec.log("world/camera/image", rr.Image(image))
        if keyframe.depth is not None:
            depth = np.where(keyframe.depth.valid_mask(), keyframe.depth.depth, 0.0).astype(np.float32)
            if depth.shape[::-1] != size:
                depth = cv2.resize(depth, size, interpolation=cv2.INTER_NEAREST)
            self.rec.log("world/camera/depth", rr.DepthImage(depth, meter=1.0))
        landmarks = keyframe.track.landmarks
        if landmarks is not None and len(landmarks):
            world = transform_points(np.asarray(keyframe.pose, np.float64), np.asarray(landmarks, np.float64))
            self.rec.log("world/landmarks", rr.Points3D(world, radii=rr.Radius.ui_points(2.0)))
        if frame.gt_pose is not None:
            self._gt.append(np.asarray(frame.gt_pose, np.float64)[:3, 3])
        if result.map_stats:
            for key, value in result.map_stats[-1].items():
                if isinstance(value, (int, float)) and not isinstance(value, bool):
                    self.rec.log(f"map/{key}", rr.Scalars(float(value)))

    def on_frame(self, result, record) -> None:
        rr = self._rr
        self._at(record.index, record.timestamp)
        pose = result.keyframes.pose(record.keyframe_id) @ record.ref_T_cam
        self.rec.log("world/camera", rr.Transform3D(translation=pose[:3, 3], mat3x3=pose[:3, :3]))
        figures = {**record.diagnostics, "lost": float(record.tracking_lost)}
        for key, value in figures.items():
            if isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value):
                self.rec.log(f"tracking/{key}", rr.Scalars(float(value)))
        self.rec.log("run/keyframes", rr.Scalars(float(len(result.keyframes))))
        self.rec.log("run/loops", rr.Scalars(float(len(result.loops))))
        n = len(result.keyframes)
        if record.is_keyframe and (n - 1) % max(1, n // PATH_SENDS) == 0:
            self._paths(result)

    def on_pose_updates(self, result, updates) -> None:
        self._paths(result)
        self._loops(result)

    def on_loop(self, result, candidate) -> None:
        self._loops(result)

    def on_metrics(self, metrics: dict) -> None:
        """The final map, once the run has written it."""
        if self.rec is None or self.dir is None or not self.max_map_points:
            return
        from giga.export.run_views import map_points

        xyz, rgb = map_points(self.dir, self.max_map_points)  # none without map.ply
        if len(xyz):
            self.rec.log("world/map", self._rr.Points3D(xyz, colors=rgb, radii=self._rr.Radius.ui_points(1.5)))

    def on_run_end(self, result) -> None:
        if self.rec is not None and len(result.keyframes):
            self._paths(result)

    def close(self) -> None:
        if self.rec is not None:
            self.rec.flush()
            self.rec.disconnect()
            self.rec = None

    # -- what is re-sent whole ------------------------------------------------------------------
    def _paths(self, result) -> None:
        rr = self._rr
        positions = np.array([result.keyframes.pose(i)[:3, 3] for i in range(len(result.keyframes))])
        self.rec.log("world/trajectory/estimate", rr.LineStrips3D([positions], colors=[[230, 80, 40]]))
        self.rec.log("world/keyframes", rr.Points3D(positions, radii=rr.Radius.ui_points(4.0),
                                                    colors=[[230, 80, 40]]))
        if len(self._gt) == len(positions):
            self.rec.log("world/trajectory/ground_truth", rr.LineStrips3D([np.array(self._gt)],
                                                                            colors=[[60, 160, 60]]))

    def _loops(self, result) -> None:
        kfs = result.keyframes
        segments = [[kfs.pose(c.query_id)[:3, 3], kfs.pose(c.match_id)[:3, 3]] for c in result.loops]
        if segments:
            self.rec.log("world/loops", self._rr.LineStrips3D(segments, colors=[[40, 120, 230]]))
