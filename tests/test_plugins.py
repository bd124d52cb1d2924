"""A third-party plugin installed as a user would: listed, selectable, isolated when broken."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from cli_helpers import NO_MAP, SMALL, read_metrics, run_cli

PLUGIN = Path(__file__).resolve().parent / "plugin_package"


@pytest.fixture(scope="module")
def plugin_env(tmp_path_factory):
    """The dummy plugin pip-installed into its own folder, put on PYTHONPATH for the CLI only."""
    target = tmp_path_factory.mktemp("site")
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
                    "--target", str(target), str(PLUGIN)], check=True, capture_output=True)
    return {"PYTHONPATH": str(target)}


def test_giga_plugins_lists_the_plugin_with_its_distribution(tmp_path, plugin_env):
    proc = run_cli("giga-plugins", "--json", cwd=tmp_path, env=plugin_env)
    assert proc.returncode == 0, proc.stderr
    listing = json.loads(proc.stdout)
    assert listing["plugins"]["dummy"].startswith("giga-dummy-plugin 0.0.1")
    options = {(o["group"], o["name"]): o for o in listing["options"]}
    noisy = options[("tracker", "noisy_gt")]
    assert noisy["distribution"] == "giga-dummy-plugin"
    assert noisy["summary"] == "Ground truth with seeded pose noise (from giga-dummy-plugin)."
    assert options[("tracker", "gt")]["distribution"] == "giga-slam"
    assert ("experiment", "dummy_noisy") in options
    assert "broken" in listing["failed"] and "broken on purpose" in listing["failed"]["broken"]


def test_broken_plugin_warns_and_the_cli_still_works(tmp_path, plugin_env):
    proc = run_cli("giga-plugins", cwd=tmp_path, env=plugin_env)
    assert proc.returncode == 0
    assert "giga plugin 'broken'" in proc.stderr and "giga-dummy-plugin" in proc.stderr
    assert "noisy_gt" in proc.stdout


def test_plugin_component_runs_and_unknown_options_list_it(tmp_path, plugin_env):
    proc = run_cli("giga", "tracker=noisy_gt", "depth=gt", *SMALL, *NO_MAP, f"hydra.run.dir={tmp_path}/run",
                   cwd=tmp_path, env=plugin_env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = read_metrics(tmp_path / "run")
    assert metrics["components"]["tracker"] == "giga_dummy_plugin.components.NoisyGroundTruthTracker"
    assert 1e-4 < metrics["ate_rmse_m"] < 0.1
    proc = run_cli("giga", "tracker=nope", cwd=tmp_path, env=plugin_env)
    assert "noisy_gt" in proc.stderr + proc.stdout


def test_plugin_experiment_selects_the_plugin_option(tmp_path, plugin_env):
    proc = run_cli("giga", "--cfg", "job", "+experiment=dummy_noisy", cwd=tmp_path, env=plugin_env)
    assert proc.returncode == 0, proc.stderr
    assert "NoisyGroundTruthTracker" in proc.stdout


def test_unavailable_component_falls_back_and_says_so(tmp_path, plugin_env):
    proc = run_cli("giga", "depth=needs_cuda", "tracker=gt", *SMALL, *NO_MAP, f"hydra.run.dir={tmp_path}/run",
                   cwd=tmp_path, env=plugin_env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    fallback = read_metrics(tmp_path / "run")["fallbacks"]["depth"]
    assert fallback["requested"] == "needs_cuda" and fallback["used"] == "gt" and "CUDA" in fallback["reason"]
    assert "fallback: depth=needs_cuda -> gt" in proc.stdout


def test_autoload_can_be_disabled(tmp_path, plugin_env):
    env = {**plugin_env, "GIGA_DISABLE_PLUGIN_AUTOLOAD": "1"}
    listing = json.loads(run_cli("giga-plugins", "--json", cwd=tmp_path, env=env).stdout)
    assert set(listing["plugins"]) == {"builtin"} and not listing["failed"]
    env["GIGA_PLUGINS"] = "dummy"
    listing = json.loads(run_cli("giga-plugins", "--json", cwd=tmp_path, env=env).stdout)
    assert set(listing["plugins"]) == {"builtin", "dummy"} and not listing["failed"]


def test_fallback_chain_skips_options_the_dataset_cannot_serve(tmp_path, plugin_env, kitti_root):
    proc = run_cli("giga", "depth=needs_cuda", "tracker=gt", "data=kitti", f"data.root={kitti_root}",
                   "data.sequence=06", "data.end=5", *NO_MAP, f"hydra.run.dir={tmp_path}/run", cwd=tmp_path,
                   env=plugin_env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    fallback = read_metrics(tmp_path / "run")["fallbacks"]["depth"]
    assert fallback["used"] == "none" and "depth=gt skipped" in fallback["reason"]
    assert read_metrics(tmp_path / "run")["components"]["depth"] is None


@pytest.mark.slow
def test_giga_plugins_check_says_what_cannot_run_here_and_what_runs_instead(tmp_path):
    proc = run_cli("giga-plugins", "--check", "renderer", "depth", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = {line.split()[0]: line for line in proc.stdout.splitlines() if line.startswith("  ")}
    assert "runs here" in lines["cpu"] and "runs here" in lines["gt"] and "tracker:" not in proc.stdout
    import torch

    if not torch.cuda.is_available():
        assert "falls back to renderer=cpu" in lines["gsplat"] and "CUDA" in lines["gsplat"]
    assert "falls back to depth=" in lines["unidepth"]  # its weights are not on PyPI
    proc = run_cli("giga-plugins", "--check", "trackers", cwd=tmp_path)
    assert proc.returncode == 2 and "--check trackers: the component groups are" in proc.stderr
