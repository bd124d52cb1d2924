"""giga-vocab and a giga run with loops, as a user runs them."""

from __future__ import annotations

import cv2
import pytest
from cli_helpers import read_metrics, run_cli

from giga.data.synthetic import SyntheticStreet
from giga.loop.vocabulary import Vocabulary


def test_giga_vocab_trains_a_file_the_detector_loads(tmp_path):
    images = tmp_path / "images" / "nested"
    images.mkdir(parents=True)
    street = SyntheticStreet(n_frames=24, seed=5)
    for i in range(0, 24, 2):
        cv2.imwrite(str(images / f"{i:03d}.png"), street.frame(i).image[..., ::-1])
    out = tmp_path / "v.npz"
    done = run_cli("giga-vocab", str(tmp_path / "images"), "-o", str(out), "-k", "5", "-L", "3", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    vocab = Vocabulary.load(out)
    assert vocab.k == 5 and vocab.depth == 3 and vocab.info["images"] == 12


@pytest.mark.parametrize("args, message", [
    (["missing_folder"], "missing_folder is not a folder"),
    (["empty"], "empty holds no .png, .jpg, .jpeg images"),
])
def test_giga_vocab_errors_name_the_folder(tmp_path, args, message):
    (tmp_path / "empty").mkdir()
    done = run_cli("giga-vocab", *args, "-o", "v.npz", cwd=tmp_path)
    assert done.returncode == 2 and message in done.stderr and "Traceback" not in done.stderr


def test_a_bad_vocabulary_file_stops_the_run_before_frame_0(tmp_path):
    (tmp_path / "bad.npz").write_text("hello")
    done = run_cli("giga", "tracker=gt", "depth=gt", "loop=dbow", f"loop.vocabulary={tmp_path / 'bad.npz'}",
                   "data.n_frames=5", "map=none", "renderer=none", "data.width=160", "data.height=48",
                   f"hydra.run.dir={tmp_path / 'run'}",
                   cwd=tmp_path)
    assert done.returncode != 0 and "bad.npz is not a giga vocabulary" in done.stderr + done.stdout


@pytest.mark.slow
def test_run_with_oracle_loops_writes_loop_pictures(tmp_path):
    run = tmp_path / "run"
    done = run_cli("giga", "tracker=gt", "depth=gt", "loop=gt_proximity", "loop.min_gap=30", "backend=sim3",
                   "map=none", "renderer=none",
                   "data.width=160", "data.height=48", f"hydra.run.dir={run}", cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    metrics = read_metrics(run)
    assert metrics["n_loops"] == 1
    pictures = sorted((run / "loops").glob("loop_0000_q*_m*.png"))
    assert len(pictures) == 1 and cv2.imread(str(pictures[0])).shape[1] == 320
