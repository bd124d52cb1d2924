"""docs/plugins.md, followed as written: its files make a package that installs, lists, runs and passes
giga's contract tests."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from cli_helpers import NO_MAP, SMALL, read_metrics, run_cli

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "plugins.md"
FILE_BLOCK = re.compile(r"^```\w+ file=(\S+)\n(.*?)^```$", re.S | re.M)


@pytest.fixture(scope="module")
def guide_package(tmp_path_factory):
    """The guide's package written out and pip-installed into a folder of its own (on PYTHONPATH)."""
    root = tmp_path_factory.mktemp("guide") / "giga-degraded-depth"
    files = FILE_BLOCK.findall(GUIDE.read_text())
    assert len(files) >= 6, "the guide's files are fenced blocks tagged file=PATH"
    for name, text in files:
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    site = root.parent / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
                    "--target", str(site), str(root)], check=True, capture_output=True)
    return root, {"PYTHONPATH": str(site)}


@pytest.mark.slow
def test_the_guides_plugin_is_listed_and_runs(tmp_path, guide_package):
    _, env = guide_package
    listing = json.loads(run_cli("giga-plugins", "--json", cwd=tmp_path, env=env).stdout)
    option = {(o["group"], o["name"]): o for o in listing["options"]}[("depth", "degraded_gt")]
    assert option["distribution"] == "giga-degraded-depth"
    assert option["summary"].startswith("The dataset's depth with a seeded relative error")
    proc = run_cli("giga", "depth=degraded_gt", "depth.relative_noise=0.1", "tracker=gt", *SMALL, *NO_MAP,
                   f"hydra.run.dir={tmp_path}/run", cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert read_metrics(tmp_path / "run")["components"]["depth"] == "giga_degraded_depth.depth.DegradedDepth"
    proc = run_cli("giga", "depth=degraded_gt", "depth.relative_nois=0.1", *SMALL, cwd=tmp_path, env=env)
    assert proc.returncode == 2 and "relative_noise" in proc.stderr + proc.stdout


@pytest.mark.slow
def test_the_guides_contract_tests_pass(guide_package):
    root, env = guide_package
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests"], cwd=root,
                          capture_output=True, text=True, env={**os.environ, **env}, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert re.search(r"\b[4-9] passed", proc.stdout), proc.stdout[-500:]
