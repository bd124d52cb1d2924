"""tracker=orbslam3 on real KITTI frames through giga's pipeline, its files, and its errors."""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest
from giga_orbslam3.settings_file import OrbExtractor, write_settings
from giga_orbslam3.tracker import ORBSLAM3Tracker
from giga_orbslam3.vocabulary import vocabulary_file

from giga.build import build_option
from giga.data.kitti import KittiOdometry
from giga.errors import ConfigError
from giga.loop.default_vocabulary import default_vocabulary
from giga.loop.vocabulary import Vocabulary
from giga.testing.configs import composed
from giga.testing.tracking_runs import run_tracker
from giga.types import Intrinsics


@pytest.fixture(scope="module", autouse=True)
def private_cache(tmp_path_factory):
    """The built-in vocabulary trained once, into a cache of this module's own."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("XDG_CACHE_HOME", str(tmp_path_factory.mktemp("cache")))
        yield


@pytest.mark.slow
@pytest.mark.parametrize("sequence, max_ate_m", [("06", 0.2), ("07", 0.5)])
def test_kitti_is_tracked_after_initialisation(kitti_root, sequence, max_ate_m):
    """ORB-SLAM3 initialises within a few frames and then tracks every frame (KITTI 07 0-159: 0.30-0.37 m)."""
    frames = list(KittiOdometry(kitti_root, sequence))
    tracker = ORBSLAM3Tracker()
    try:
        run = run_tracker(tracker, frames)
    finally:
        tracker.close()
    first_tracked = int(np.argmax(~run.lost))
    assert first_tracked <= 5 and not run.lost[first_tracked:].any()
    assert run.all_finite()
    assert run.ate() <= max_ate_m


def test_the_settings_file_is_what_opencv_reads(tmp_path):
    intrinsics = Intrinsics(707.0912, 707.0912, 601.8873, 183.1104, 1226, 370)
    path = write_settings(tmp_path / "s.yaml", intrinsics, 10.0, OrbExtractor(n_features=1500))
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)  # ORB-SLAM3 reads it with cv::FileStorage
    try:
        assert fs.getNode("File.version").string() == "1.0"
        assert fs.getNode("Camera1.fx").real() == pytest.approx(707.0912)
        assert fs.getNode("Camera1.cy").real() == pytest.approx(183.1104)
        assert int(fs.getNode("Camera.width").real()) == 1226 and int(fs.getNode("Camera.height").real()) == 370
        assert int(fs.getNode("ORBextractor.nFeatures").real()) == 1500
    finally:
        fs.release()


def test_a_giga_vocabulary_is_converted_once_and_a_text_one_used_as_it_is(tmp_path):
    vocab = default_vocabulary(k=4, depth=6)
    npz = vocab.save(tmp_path / "v.npz")
    text = vocabulary_file(str(npz))
    assert text.suffix == ".txt" and Vocabulary.load(text).n_words == vocab.n_words
    assert vocabulary_file(str(npz)) == text  # cached by content
    assert vocabulary_file(str(text)) == text


@pytest.mark.parametrize("name, content, message", [
    ("missing.txt", None, "missing.txt does not exist"),
    ("voc.bin", b"x", "must be a DBoW2 text vocabulary"),
    ("notes.txt", b"hello world\n", "is not a DBoW2 text vocabulary"),
    ("bad.npz", b"not a zip", "bad.npz is not a giga vocabulary"),
])
def test_a_bad_vocabulary_is_one_sentence_naming_the_key(tmp_path, name, content, message):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(ConfigError, match=f"^tracker.vocabulary: .*{message}"):
        vocabulary_file(str(path))


def test_without_the_bindings_the_run_falls_back_to_dfvo(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyorbslam3", None)  # import fails, as without the wheel or libGL
    tracker, fallback = build_option("tracker", "orbslam3", composed("tracker=orbslam3"),
                                     lambda g, option: composed(f"{g}={option}", "tracker/features=sift")[g],
                                     {"gt_poses": True, "gt_depth": True})
    assert type(tracker).__name__ == "DFVOTracker"
    assert fallback.used == "dfvo" and "pip install pyorbslam3" in fallback.reason
    tracker.close()


@pytest.mark.slow
def test_giga_runs_it_on_the_embedded_street(tmp_path):
    """What a user runs after ``pip install plugins/giga-orbslam3``."""
    run, console = tmp_path / "run", tmp_path / "orbslam3.log"
    done = subprocess.run([sys.executable, "-m", "giga.cli.main", "tracker=orbslam3", "depth=none", "map=none",
                           "loop=none", "backend=none", "renderer=none", "data.n_frames=40",
                           f"tracker.console_log={console}", f"hydra.run.dir={run}"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    # ORB-SLAM3's own messages go to its file, not into giga's output
    assert "ORB-SLAM" in console.read_text() and "ORB-SLAM" not in done.stdout
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["status"] == "completed" and metrics["n_frames"] == 40
    assert metrics["components"]["tracker"].startswith("giga_orbslam3.tracker.ORBSLAM3Tracker")
    assert metrics["n_lost"] <= 5
