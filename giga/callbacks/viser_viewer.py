"""``viewer=viser``: the run in a web page as it happens (viser, as nerfstudio and gsplat use).

Open the address it prints (``http://127.0.0.1:8080`` by default; the next free port when that one
is taken). The page shows the keyframes' path and the true one (Sim(3)-aligned to it, as the ATE
is), the keyframes as camera frustums (the newest ``frustum_images`` with their images), the current
camera, loop closures as segments, the map's splats seen from the newest keyframe (every
``map_every`` keyframes), that view rendered beside the keyframe's image, and the run's figures.
After the run the final map (``map.ply``) replaces the live one and, when the run was started from a
terminal, the page keeps serving until Ctrl-C (``viewer.keep_serving``: auto; true always, which
holds a script or a sweep until it is interrupted; false: the run exits as usual).

Tracking never waits for the page: the callback's events only note what changed (a pose, a
reference to the keyframe's image), and the ``giga-viewer`` thread turns the newest state into
scene updates at most every ``refresh_s`` seconds, reading the map through its lock. A browser may
connect and disconnect at any time: viser keeps the scene and sends it whole to each new page.
"""

from __future__ import annotations

import logging
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from giga.callbacks.base import Callback
from giga.errors import ComponentUnavailable, ConfigError

log = logging.getLogger("giga")

ESTIMATE, TRUTH, LOOPS, CURRENT = (230, 80, 40), (60, 160, 60), (40, 120, 230), (250, 200, 30)
FINAL_FIGURES = ("status", "ate_rmse_m", "psnr", "ssim", "lpips", "psnr_novel", "fps", "n_lost", "peak_rss_mb")


@dataclass
class _State:
    """What the events noted since the viewer thread last looked (guarded by the viewer's lock)."""

    keyframe_poses: dict[int, np.ndarray] = field(default_factory=dict)  # id -> world_T_cam, current
    keyframe_images: dict[int, np.ndarray] = field(default_factory=dict)  # the newest ones, for frustums
    keyframe_intrinsics: dict[int, object] = field(default_factory=dict)
    current: np.ndarray | None = None  # the newest frame's world_T_cam, as tracked
    truth: dict[int, np.ndarray] = field(default_factory=dict)  # keyframe id -> its true world_T_cam, when known
    loops: list[tuple[int, int]] = field(default_factory=list)
    poses_moved: bool = False
    figures: dict = field(default_factory=dict)
    final: dict | None = None  # the run's metrics, once written (then shown with every redraw)


def serves_after_the_run(keep_serving: bool | str) -> bool:
    """``auto``: only where someone can end it, a run started from a terminal (not a script, a pipe or a
    scheduler's job, which would wait for a Ctrl-C that never comes)."""
    if keep_serving == "auto":
        return sys.stdin is not None and sys.stdin.isatty()
    if not isinstance(keep_serving, bool):
        raise ConfigError(f"viewer.keep_serving must be auto, true or false, got {keep_serving!r}")
    return keep_serving


class ViserViewer(Callback):
    def __init__(
        self,
        host: str = "127.0.0.1",  # the address served: 0.0.0.0 to reach it from other machines
        port: int = 8080,  # the next free one when taken (the address is printed)
        # after the run, until Ctrl-C: auto = when started from a terminal; true: always (a script or sweep then
        # waits for the Ctrl-C); false: exit as usual
        keep_serving: bool | str = "auto",
        refresh_s: float = 0.5,  # the page is redrawn at most this often (seconds)
        # the live map (splats seen from the newest keyframe, and their render) every this many keyframes; 0: off
        map_every: int = 5,
        max_splats: int = 200_000,  # the most opaque splats sent to the page (0: no splats)
        image_width: int = 320,  # keyframe images and renders are sent at most this wide
        frustum_images: int = 20,  # the newest this many keyframe frustums carry their image
        dir: str | None = None,  # the run folder, whose final map.ply is shown after the run; the run sets it
    ):
        try:
            import viser
        except ImportError as exc:
            raise ComponentUnavailable("viewer=viser needs the viser package: pip install 'giga-slam[viewer]'") from exc
        if refresh_s <= 0 or map_every < 0 or max_splats < 0 or image_width < 1 or frustum_images < 0:
            raise ConfigError("viewer: refresh_s must be > 0, image_width >= 1, and map_every, max_splats and "
                              "frustum_images >= 0")
        self._viser = viser
        self.host, self.port, self.refresh_s = host, port, refresh_s
        self.keep_serving = serves_after_the_run(keep_serving)
        self.map_every, self.max_splats, self.image_width = map_every, max_splats, image_width
        self.frustum_images = frustum_images
        self.dir = Path(dir) if dir else None
        self.server = None
        self._state, self._lock, self._wake, self._stop = _State(), threading.Lock(), threading.Event(), False
        self._thread: threading.Thread | None = None
        self._map_hooks = None
        self._mapped_at = -1  # keyframe the live map was last shown from
        self._final_drawn = False  # the final map replaced the live one
        self._framed_extent = 0.0  # the size of the path the initial view was set for
        self._shown: dict[int, bool] = {}  # keyframe frustums in the scene: id -> shown with its image
        self._start, self._first = time.perf_counter(), 0
        self._draws, self._draw_cpu_s = 0, 0.0  # what drawing cost (its thread's CPU time), logged at close

    @property
    def url(self) -> str | None:
        return None if self.server is None else f"http://{self.host}:{self.server.get_port()}"

    # -- events (the run's thread: note, never draw) ---------------------------------------------
    def on_run_start(self, result) -> None:
        self.server = self._viser.ViserServer(host=self.host, port=self.port, label="giga", verbose=False)
        self.server.scene.set_up_direction("-y")  # giga's world is the first OpenCV camera: y down
        self._gui = {"figures": self.server.gui.add_markdown("starting"),
                     "frame": None, "render": None}
        log.info("viewer: %s", self.url)
        print(f"giga: viewer at {self.url}", flush=True)
        self._start, self._first = time.perf_counter(), len(result.frames)  # a resumed run's rate: this process's
        self._thread = threading.Thread(target=self._loop, name="giga-viewer", daemon=True)
        self._thread.start()

    def watch_map(self, result, render, gaussians) -> None:
        self._map_hooks = (render, gaussians)

    def on_keyframe(self, result, keyframe) -> None:
        with self._lock:
            s = self._state
            s.keyframe_poses[keyframe.id] = np.array(keyframe.pose, np.float64)
            s.keyframe_images[keyframe.id] = keyframe.frame.image  # a reference: frames are not changed
            s.keyframe_intrinsics[keyframe.id] = keyframe.frame.intrinsics
            if keyframe.frame.gt_pose is not None:
                s.truth[keyframe.id] = np.array(keyframe.frame.gt_pose, np.float64)
            for old in [k for k in s.keyframe_images if k <= keyframe.id - max(self.frustum_images, 1)]:
                del s.keyframe_images[old]

    def on_frame(self, result, record) -> None:
        with self._lock:
            s = self._state
            s.current = result.keyframes.pose(record.keyframe_id) @ record.ref_T_cam
            n = len(result.frames)
            s.figures = {"frames": n, "keyframes": len(result.keyframes), "loops": len(result.loops),
                         "lost": s.figures.get("lost", 0) + int(record.tracking_lost),
                         "frames/s": (n - self._first) / max(time.perf_counter() - self._start, 1e-9)}

    def on_pose_updates(self, result, updates) -> None:
        with self._lock:
            for kf_id, pose in zip(updates.keyframe_ids, updates.new_poses, strict=True):
                self._state.keyframe_poses[int(kf_id)] = np.array(pose, np.float64)
            self._state.poses_moved = True

    def on_loop(self, result, candidate) -> None:
        with self._lock:
            self._state.loops.append((candidate.query_id, candidate.match_id))

    def on_metrics(self, metrics: dict) -> None:
        with self._lock:
            self._state.final = dict(metrics)
        self._wake.set()

    def close(self) -> None:
        """Stop drawing, the final state drawn; the page stays up for ``linger`` when it keeps serving."""
        if self._thread is not None:
            self._stop = True
            self._wake.set()
            self._thread.join()
            self._thread = None
            log.info("viewer: %d redraws, %.2f s of CPU on its thread", self._draws, self._draw_cpu_s)
        if self.server is not None and not self.keep_serving:
            self.server.stop()
            self.server = None

    def linger(self) -> None:
        if self.server is None:
            return
        print(f"giga: viewer serving the final state at {self.url}; Ctrl-C to stop", flush=True)
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
        finally:
            self.server.stop()
            self.server = None

    # -- drawing (the giga-viewer thread) -------------------------------------------------------
    def _loop(self) -> None:
        while True:
            self._wake.wait(self.refresh_s)
            self._wake.clear()
            stopping = self._stop
            cpu = time.thread_time()
            try:
                self._draw()
            except Exception as exc:  # a viewer must never stop the run
                log.warning("viewer: drawing failed (%s: %s)", type(exc).__name__, exc)
            self._draws, self._draw_cpu_s = self._draws + 1, self._draw_cpu_s + time.thread_time() - cpu
            if stopping:
                return
            time.sleep(self.refresh_s)

    def _draw(self) -> None:
        with self._lock:
            s = self._state
            if s.current is None:  # a keyframe is noted before its frame: draw both together
                return
            poses, current = dict(s.keyframe_poses), s.current
            truth, loops = dict(s.truth), list(s.loops)
            moved, figures, final = s.poses_moved, dict(s.figures), s.final
            images, intrinsics = dict(s.keyframe_images), dict(s.keyframe_intrinsics)
            s.poses_moved = False
        scene = self.server.scene
        path = np.array([poses[kf][:3, 3] for kf in sorted(poses)])
        fresh = [k for k in sorted(poses) if k not in self._shown]
        if fresh or moved:  # the paths change only with their keyframes
            _polyline(scene, "/trajectory/estimate", path, ESTIMATE)
            if len(truth) == len(poses):
                _polyline(scene, "/trajectory/ground_truth", _aligned_truth(truth, poses), TRUTH)
        scale = _frustum_scale(path)
        self._frame_the_path(path, scale)
        with_images = images if self.frustum_images else {}
        for kf in (sorted(poses) if moved else fresh):
            self._frustum(f"/keyframes/{kf:06d}", poses[kf], intrinsics[kf], with_images.get(kf), scale)
        for kf in [k for k, with_image in self._shown.items() if with_image and k not in with_images]:
            self._frustum(f"/keyframes/{kf:06d}", poses[kf], intrinsics[kf], None, scale)  # its image aged out
        K = intrinsics[max(intrinsics)]
        scene.add_camera_frustum("/camera", fov=_fov(K), aspect=K.width / K.height, scale=1.5 * scale,
                                 color=CURRENT, wxyz=_wxyz(current), position=current[:3, 3])
        if loops:
            segments = np.array([[poses[a][:3, 3], poses[b][:3, 3]] for a, b in loops if a in poses and b in poses])
            scene.add_line_segments("/loops", segments, LOOPS, thickness=2.0, thickness_units="screen")
        newest = max(poses)
        if self._map_hooks is not None and self.map_every and newest - self._mapped_at >= self.map_every:
            self._mapped_at = newest
            self._live_map(poses[newest], intrinsics[newest], images.get(newest))
        if final is not None:
            if not self._final_drawn:
                self._final_drawn = True
                self._final_map()
            figures.update({k: final[k] for k in FINAL_FIGURES if final.get(k) is not None})
        self._gui["figures"].content = "\n".join(f"- **{k}**: {_shown(v)}" for k, v in figures.items())

    def _frame_the_path(self, path: np.ndarray, scale: float) -> None:
        """A page opened (or reset) now starts above and behind the path, all of it in view."""
        extent = max(float(np.linalg.norm(np.ptp(path, axis=0))), 20.0 * scale)
        if extent <= 1.2 * self._framed_extent:
            return
        self._framed_extent = extent
        centre = path.mean(axis=0)
        camera = self.server.initial_camera
        camera.look_at = centre
        camera.position = centre + extent * np.array([0.0, -0.8, -0.6])  # up is -y, forward +z
        camera.up = (0.0, -1.0, 0.0)

    def _frustum(self, name: str, pose: np.ndarray, K, image: np.ndarray | None, scale: float) -> None:
        thumb = None if image is None else _thumbnail(image, self.image_width)
        self.server.scene.add_camera_frustum(name, fov=_fov(K), aspect=K.width / K.height, scale=scale,
                                             color=ESTIMATE, image=thumb, format="jpeg", wxyz=_wxyz(pose),
                                             position=pose[:3, 3])
        self._shown[int(name.rsplit("/", 1)[1])] = thumb is not None

    def _live_map(self, pose: np.ndarray, K, image: np.ndarray | None) -> None:
        import torch

        render, gaussians = self._map_hooks
        small = K.scaled(min(self.image_width, K.width), max(1, round(K.height * min(self.image_width, K.width)
                                                                          / K.width)))
        with torch.no_grad():
            seen = gaussians(pose, K)
            if not len(seen):  # the map has not taken its first keyframe in yet
                return
            picture = render(pose, small).color.clamp(0, 1)
        self._splats("/map/live", seen)
        self._image("render", (picture.cpu().numpy() * 255 + 0.5).astype(np.uint8))
        if image is not None:
            self._image("frame", _thumbnail(image, self.image_width))

    def _final_map(self) -> None:
        if self.dir is None or not (self.dir / "map.ply").is_file():
            return
        from giga.map.ply import load_ply

        self._splats("/map/final", load_ply(str(self.dir / "map.ply")))
        self.server.scene.remove_by_name("/map/live")

    def _splats(self, name: str, gaussians) -> None:
        if not len(gaussians) or not self.max_splats:
            return
        from giga.export.run_views import most_opaque

        keep = most_opaque(gaussians, self.max_splats)
        g = {k: getattr(gaussians, k).detach().cpu().numpy()[keep].astype(np.float32)
             for k in ("means", "quats", "scales", "colors", "opacities")}
        covariances = _covariances(g["quats"], g["scales"])
        self.server.scene.add_gaussian_splats(name, centers=g["means"], covariances=covariances,
                                              rgbs=np.clip(g["colors"], 0, 1), opacities=g["opacities"][:, None])

    def _image(self, key: str, image: np.ndarray) -> None:
        if self._gui[key] is None:
            self._gui[key] = self.server.gui.add_image(image, label=key, format="jpeg")
        else:
            self._gui[key].image = image


def _aligned_truth(truth: dict[int, np.ndarray], poses: dict[int, np.ndarray]) -> np.ndarray:
    """The true keyframe positions Sim(3)-aligned to the estimate (a monocular run has its own
    scale and frame), as the ATE aligns them; unaligned while too few to align."""
    from giga.eval.trajectory import AlignmentError, align_trajectory

    ids = sorted(poses)
    true = np.stack([truth[i] for i in ids])
    try:
        return align_trajectory(true, np.stack([poses[i] for i in ids]), "sim3")[:, :3, 3]
    except AlignmentError:  # fewer than three keyframes, or all on one spot
        return true[:, :3, 3]


def _polyline(scene, name: str, points: np.ndarray, colour) -> None:
    if len(points) >= 2:
        scene.add_line_segments(name, np.stack([points[:-1], points[1:]], axis=1), colour, thickness=2.0,
                                thickness_units="screen")


def _frustum_scale(path: np.ndarray) -> float:
    """Frustums half a keyframe spacing deep (the scene's scale is whatever the run's is)."""
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1) if len(path) > 1 else np.zeros(0)
    steps = steps[steps > 0]
    return 0.5 * float(np.median(steps)) if len(steps) else 0.1


def _fov(K) -> float:
    return float(2 * np.arctan2(K.height / 2, K.fy))


def _wxyz(pose: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(pose[:3, :3]).as_quat()
    return np.array([w, x, y, z])


def _covariances(wxyz: np.ndarray, scales: np.ndarray) -> np.ndarray:
    """[N, 3, 3] R diag(s^2) R^T of each Gaussian."""
    from scipy.spatial.transform import Rotation

    R = Rotation.from_quat(wxyz[:, [1, 2, 3, 0]]).as_matrix()
    return np.einsum("nij,nj,nkj->nik", R, scales.astype(np.float64) ** 2, R).astype(np.float32)


def _thumbnail(image: np.ndarray, width: int) -> np.ndarray:
    if image.shape[1] <= width:
        return image
    height = max(1, round(image.shape[0] * width / image.shape[1]))
    return cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA)


def _shown(value) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)
