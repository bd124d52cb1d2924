"""viewer=viser: a page that connects and leaves at any time during a run sees it, the final state is
served until Ctrl-C, and the run's exit status is the run's. The scene is read as viser's browser
client receives it: the websocket messages, decoded."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import time
from collections import Counter
from pathlib import Path

import cv2
import msgspec
import numpy as np
import pytest
import viser
import zstandard
from cli_helpers import BIN, MAP_RUN, NO_MAP, ORACLE
from websockets.sync.client import connect

from giga.callbacks.viser_viewer import ESTIMATE, ViserViewer
from giga.errors import ConfigError
from giga.eval.trajectory_io import read_trajectory


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _page(port: int, seconds: float, abrupt: bool = False, until=None) -> list[dict]:
    """The messages a browser page receives in ``seconds`` after connecting, or until ``until(messages)``
    holds; ``abrupt``: then it vanishes without closing the connection (a tab killed, a laptop lid shut)."""
    received = []
    with connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None) as ws:
        if abrupt:
            ws.socket.shutdown(socket.SHUT_RDWR)
            return received
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0 and not (until and until(received)):
            try:
                raw = ws.recv(timeout=left)
            except TimeoutError:
                break
            size, packed = int.from_bytes(raw[:8], "little"), int.from_bytes(raw[8:16], "little")
            inner = zstandard.ZstdDecompressor().decompress(raw[16:16 + packed], max_output_size=size)
            received += msgspec.msgpack.decode(inner)["messages"]
    return received


def _names(messages: list[dict], kind: str) -> set[str]:
    return {m.get("name") for m in messages if m.get("type") == kind}


@pytest.mark.slow
def test_pages_coming_and_going_during_a_run_then_the_final_state_until_ctrl_c(tmp_path):
    port = _free_port()
    args = [str(BIN / "giga"), *MAP_RUN, "data.end=12", "viewer=viser", f"viewer.port={port}", "viewer.refresh_s=0.1",
            "viewer.map_every=1", "viewer.keep_serving=true", f"hydra.run.dir={tmp_path}/run"]
    proc = subprocess.Popen(args, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            env={**os.environ, "OMP_NUM_THREADS": "1", "HYDRA_FULL_ERROR": "0"})
    try:
        lines = iter(proc.stdout.readline, "")
        assert any(f"viewer at http://127.0.0.1:{port}" in line for line in lines)
        visits, run_dir = 0, tmp_path / "run"
        while "serving the final state" not in (line := next(lines)):  # pages come and go while it runs
            if proc.poll() is not None:
                pytest.fail(f"the run ended while pages came and went (exit {proc.returncode}), at: {line}")
            _page(port, 0.2, abrupt=visits % 2 == 1)
            visits += 1
        assert visits >= 3
        assert json.loads((run_dir / "metrics.json").read_text())["status"] == "completed"
        final = _page(port, 3.0)  # a page opened after the run: the whole final scene
        kinds = Counter(m.get("type") for m in final)
        frustums = _names(final, "CameraFrustumMessage")
        n_keyframes = len(read_trajectory(run_dir / "keyframes.txt", "tum")[0])
        assert {f"/keyframes/{i:06d}" for i in range(n_keyframes)} | {"/camera"} == frustums
        assert {"/trajectory/estimate", "/trajectory/ground_truth"} <= _names(final, "LineSegmentsMessage")
        assert _names(final, "GaussianSplatsMessage") == {"/map/final"}  # the live map replaced
        assert kinds["GuiImageMessage"] == 2  # the newest keyframe and its render
        markdown = [m for m in final if m.get("type") == "GuiUpdateMessage"][-1]["updates"]["_markdown"]
        assert "**status**: completed" in markdown and "**psnr**" in markdown
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0  # Ctrl-C ends the serving; the run itself completed
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _start(tmp_path: Path, port: int, *extra: str) -> subprocess.Popen:
    args = [str(BIN / "giga"), *MAP_RUN, "data.end=12", "viewer=viser", f"viewer.port={port}", *extra,
            "viewer.keep_serving=true", f"hydra.run.dir={tmp_path}/run"]
    return subprocess.Popen(args, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            env={**os.environ, "OMP_NUM_THREADS": "1", "HYDRA_FULL_ERROR": "0"})


@pytest.mark.slow
def test_headless_chromium_draws_the_path_and_the_map(tmp_path):
    """The page as a browser draws it (three.js on software WebGL): not a blank canvas. The
    screenshot stays in the test's folder."""
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        pytest.skip("no chromium: scripts/setup.sh installs the distribution's package as root")
    port = _free_port()
    proc = _start(tmp_path, port)
    try:
        assert any("serving the final state" in line for line in iter(proc.stdout.readline, ""))
        shot = tmp_path / "viewer.png"
        subprocess.run([browser, "--headless=new", "--no-sandbox", "--use-angle=swiftshader",
                        "--enable-unsafe-swiftshader", "--window-size=1280,800", "--virtual-time-budget=20000",
                        f"--screenshot={shot}", f"http://127.0.0.1:{port}"], capture_output=True, timeout=120)
        image = cv2.cvtColor(cv2.imread(str(shot)), cv2.COLOR_BGR2RGB).astype(int)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    scene = image[150:, :900]  # below the browser's notices, left of the figures panel
    path = _shade_of(scene, ESTIMATE)
    assert path.sum() > 200, f"no path or frustum drawn ({shot})"
    # measured 9-10 % with the map in view, 1 % with only frustums in view: the splats are drawn
    splats = (np.abs(scene - 255).sum(axis=2) > 60) & ~path  # the background is white
    assert splats.mean() > 0.03, f"no map: {splats.mean():.3f} of the canvas drawn besides the path ({shot})"


@pytest.mark.slow
def test_a_loop_closure_is_drawn_and_the_frustums_stand_at_the_final_poses(tmp_path):
    port = _free_port()
    args = [str(BIN / "giga"), *ORACLE, *NO_MAP, "loop=gt_proximity", "backend=sim3", "data.width=160",
            "data.height=48", "viewer=viser", f"viewer.port={port}", "viewer.keep_serving=true",
            f"hydra.run.dir={tmp_path}/run"]
    proc = subprocess.Popen(args, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    run_dir = tmp_path / "run"
    try:
        assert any("serving the final state" in line for line in iter(proc.stdout.readline, ""))
        _, keyframes = read_trajectory(run_dir / "keyframes.txt", "tum")  # written before the page serves
        names = {f"/keyframes/{i:06d}" for i in range(len(keyframes))}
        # the page's whole state, however long a loaded machine takes to send it
        final = _page(port, 30.0, until=lambda m: names <= _names(m, "CameraFrustumMessage")
                      and "/loops" in _names(m, "LineSegmentsMessage"))
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    assert json.loads((run_dir / "metrics.json").read_text())["n_loops"] >= 1
    assert "/loops" in _names(final, "LineSegmentsMessage")
    # viser sends no position for a node created at its default, the origin (keyframe 0 may stand there)
    positions = {name: (0.0, 0.0, 0.0) for name in _names(final, "CameraFrustumMessage")}
    positions.update({m["name"]: m["position"] for m in final if m.get("type") == "SetPositionMessage"})
    for i, pose in enumerate(keyframes):  # after the backend's corrections (small here: true poses)
        assert np.allclose(positions[f"/keyframes/{i:06d}"], pose[:3, 3], atol=1e-4)


def _shade_of(image: np.ndarray, colour) -> np.ndarray:
    """Pixels of ``colour`` over the white background, thin lines' anti-aliased blends included."""
    white, towards = np.array([255.0, 255.0, 255.0]), np.array(colour, float) - 255.0
    t = ((image - white) @ towards) / (towards @ towards)
    off_line = np.linalg.norm(image - white - t[..., None] * towards, axis=2)
    return (t > 0.2) & (off_line < 20)


def test_the_true_path_is_drawn_aligned_to_a_monocular_estimate():
    """A monocular run has its own scale and world: the true path is shown Sim(3)-aligned, as scored."""
    from giga.callbacks.viser_viewer import _aligned_truth
    from giga.geometry import make_pose, so3_exp

    rng = np.random.default_rng(0)
    estimate = {i: make_pose(so3_exp(rng.normal(scale=0.1, size=3)), rng.normal(size=3) * [5, 0.3, 5])
                for i in range(6)}
    world = make_pose(so3_exp(np.array([0.2, -1.0, 0.3])), np.array([4.0, -2.0, 7.0]), scale=3.0)
    truth = {i: world @ pose for i, pose in estimate.items()}
    truth = {i: np.vstack([np.hstack([p[:3, :3] / 3.0, p[:3, 3:]]), [0, 0, 0, 1]]) for i, p in truth.items()}
    aligned = _aligned_truth(truth, estimate)
    assert np.allclose(aligned, np.stack([estimate[i][:3, 3] for i in range(6)]), atol=1e-6)
    two = {i: estimate[i] for i in (0, 1)}
    assert np.allclose(_aligned_truth({i: truth[i] for i in (0, 1)}, two), [truth[0][:3, 3], truth[1][:3, 3]])


def test_bad_settings_are_refused():
    with pytest.raises(ConfigError, match="refresh_s"):
        ViserViewer(refresh_s=0)
    with pytest.raises(ConfigError, match="image_width"):
        ViserViewer(image_width=0)


def test_it_keeps_serving_after_the_run_only_when_started_from_a_terminal(monkeypatch):
    """A script, a pipe or a scheduler's job has no one to press Ctrl-C: auto lets the run exit."""
    from giga.callbacks.viser_viewer import serves_after_the_run

    class Stdin:
        def __init__(self, tty: bool):
            self.tty = tty

        def isatty(self) -> bool:
            return self.tty

    for tty in (True, False):
        monkeypatch.setattr("sys.stdin", Stdin(tty))
        assert serves_after_the_run("auto") is tty
    assert serves_after_the_run(True) and not serves_after_the_run(False)
    with pytest.raises(ConfigError, match="viewer.keep_serving must be auto, true or false"):
        serves_after_the_run("sometimes")


def test_a_viewer_without_a_page_or_a_map_draws_and_stops(tmp_path):
    """The viewer's own lifecycle, in process: drawing thread started and stopped, the server freed."""
    from giga.pipeline import RunResult

    viewer = ViserViewer(port=_free_port(), keep_serving=False, refresh_s=0.05, dir=str(tmp_path))
    viewer.on_run_start(RunResult())
    viewer.on_metrics({"status": "completed"})
    viewer.close()
    assert viewer.server is None and viewer._thread is None
    viewer.linger()  # nothing to serve: returns at once
    assert not Path(tmp_path / "map.ply").exists()
