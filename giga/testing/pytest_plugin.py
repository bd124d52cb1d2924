"""giga's pytest plugin (entry point ``pytest11``): the real test data, for giga's tests and any plugin's.

Loaded by pytest wherever giga is installed. It adds ``--giga-data PATH`` (default
``$GIGA_TEST_DATA``, else the first ``shared/data`` folder at or above the rootdir), the
``test_data`` and ``kitti_root`` fixtures, which skip with the reason when the data is absent, the
``slow`` marker, and a header line naming the data folder and the giga plugins installed. The
contract tests themselves come from :mod:`giga.testing.registered`.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--giga-data", default=None, metavar="PATH",
                     help="folder of giga's real test data (default: $GIGA_TEST_DATA, else ../shared/data)")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "slow: whole runs and real-data tests")


def data_root(config: pytest.Config) -> Path | None:
    """The real data folder: ``--giga-data``, ``$GIGA_TEST_DATA``, or ``shared/data`` at or above the rootdir."""
    given = config.getoption("--giga-data") or os.environ.get("GIGA_TEST_DATA")
    if given:
        return Path(given).expanduser()
    root = Path(config.rootpath)
    return next((d / "shared" / "data" for d in (root, *root.parents) if (d / "shared" / "data").is_dir()), None)


def pytest_report_header(config: pytest.Config) -> list[str]:
    from giga.plugins.manager import load_plugins

    root = data_root(config)
    plugins = ", ".join(sorted(load_plugins().distributions.values())) or "none"
    return [f"giga: test data {root if root and root.is_dir() else 'not found (--giga-data)'}; plugins {plugins}"]


@pytest.fixture(scope="session")
def test_data(request: pytest.FixtureRequest) -> Path:
    """The real data folder; skips the test when it is absent."""
    root = data_root(request.config)
    if root is None or not root.is_dir():
        pytest.skip("real test data not found: pass --giga-data PATH or set GIGA_TEST_DATA")
    return root


@pytest.fixture(scope="session")
def kitti_root(test_data: Path) -> Path:
    """``kitti_odometry`` under the test data (KITTI 06 frames 0-50, 07 frames 0-159); skips when absent."""
    root = test_data / "kitti_odometry"
    if not (root / "sequences" / "06").is_dir():
        pytest.skip(f"KITTI odometry frames not found under {root}")
    return root
