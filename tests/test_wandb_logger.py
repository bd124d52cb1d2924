"""logger=wandb: each giga run is one named wandb run with its config, and a resumed run logs into it again."""

from __future__ import annotations

import pytest

from giga.callbacks.wandb_logger import ID_FILE, WandbLogger
from giga.pipeline import RunResult


@pytest.fixture
def offline(monkeypatch):
    for name in ("WANDB_MODE", "WANDB_API_KEY", "WANDB_RUN_ID", "WANDB_RESUME"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("WANDB_SILENT", "true")


def test_a_resumed_run_logs_into_the_same_wandb_run(tmp_path, offline):
    run_dir = tmp_path / "kitti07-sift"
    config = {"tracker": {"_target_": "giga.tracker.dfvo.tracker.DFVOTracker"}, "seed": 3}
    first = WandbLogger(dir=str(run_dir), run_config=config)
    first.on_run_start(RunResult())
    run_id, name = first.run.id, first.run.name
    assert dict(first.run.config)["seed"] == 3 and dict(first.run.config)["tracker"] == config["tracker"]
    first.close()
    assert name == "kitti07-sift" and (run_dir / ID_FILE).read_text().strip() == run_id

    again = WandbLogger(dir=str(run_dir), run_config=config)  # giga resume=RUN_DIR builds it anew
    again.on_run_start(RunResult())
    assert again.run.id == run_id
    again.close()
    other = WandbLogger(dir=str(tmp_path / "another-run"), group="ablation_lod")
    other.on_run_start(RunResult())
    assert other.run.id != run_id and other.run.group == "ablation_lod"
    other.close()
