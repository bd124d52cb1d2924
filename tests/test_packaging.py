"""giga as a real wheel, run from any directory; light imports; a bounded torch requirement."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from cli_helpers import NO_MAP, ORACLE, SMALL, read_metrics

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(out),
                    str(REPO)], check=True, capture_output=True)
    (path,) = out.glob("giga_slam-*.whl")
    return path


def test_wheel_ships_the_configs_and_a_bounded_torch(wheel):
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        metadata = next(zf.read(n).decode() for n in names if n.endswith("METADATA"))
    assert "giga/conf/giga.yaml" in names
    assert "giga/renderer/csrc/rasterize.h" in names, "the CPU rasteriser's sources must ship to compile"
    for group in ("data", "tracker", "depth", "map", "renderer", "loop", "backend", "logger", "experiment"):
        assert any(n.startswith(f"giga/conf/{group}/") and n.endswith(".yaml") for n in names), group
    torch_req = next(line for line in metadata.splitlines() if line.startswith("Requires-Dist: torch"))
    assert "<" in torch_req, f"torch must be bounded: {torch_req}"


@pytest.mark.slow
def test_installed_wheel_runs_from_another_directory(wheel, tmp_path):
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), str(wheel)],
                   check=True, capture_output=True)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"}
    where = subprocess.run([sys.executable, "-c", "import giga; print(giga.__file__)"], cwd=elsewhere, env=env,
                           capture_output=True, text=True, check=True).stdout
    assert where.startswith(str(site)), f"giga imported from {where}, not from the wheel"
    proc = subprocess.run([str(site / "bin" / "giga"), *SMALL, *ORACLE, *NO_MAP, "hydra.run.dir=run"], cwd=elsewhere,
                          env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert read_metrics(elsewhere / "run")["status"] == "completed"


def test_cli_entry_points_do_not_import_torch():
    code = ("import sys; import giga.cli.main, giga.cli.eval, giga.cli.plugins; "
            "from giga.plugins.manager import load_plugins; load_plugins(); "
            "assert 'torch' not in sys.modules, 'torch imported at CLI start-up'")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_core_never_imports_torchvision():
    code = ("import sys, giga.pipeline, giga.build, giga.outputs, giga.eval.image_metrics, giga.testing.contracts; "
            "assert 'torchvision' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)
