"""``giga depth=unidepth`` where UniDepth cannot run: the fallback is taken and said before frame 0."""

from __future__ import annotations

import importlib.util
import re

import pytest
from cli_helpers import NO_MAP, read_metrics, run_cli


@pytest.mark.slow
def test_unidepth_falls_back_with_the_install_hint(tmp_path):
    if importlib.util.find_spec("unidepth") is not None:
        pytest.skip("unidepth is installed here: the fallback path is not taken")
    env = {"HF_HUB_OFFLINE": "1", "HF_HOME": str(tmp_path / "hf"), "HF_HUB_CACHE": None}
    run_dir = tmp_path / "run"
    proc = run_cli("giga", "depth=unidepth", "data.n_frames=20", "data.width=160", "data.height=48", *NO_MAP,
                   f"hydra.run.dir={run_dir}", cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    fallback = read_metrics(run_dir)["fallbacks"]["depth"]
    assert fallback["requested"] == "unidepth" and fallback["used"] == "gt"
    assert "pip install" in fallback["reason"] and "Depth-Anything-V2" in fallback["reason"]
    output = proc.stdout + proc.stderr
    assert "git+https://github.com/lpiccinelli-eth/UniDepth.git@" in output
    log = (run_dir / "giga.log").read_text()
    hint = log.find("lpiccinelli-eth/UniDepth.git@")
    run_start, progress = log.find("giga: 20 frames of synthetic"), re.search(r"\] - frame \d+/20", log)
    assert -1 < hint < run_start < progress.start(), "the install hint comes before the run starts"
