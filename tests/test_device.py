"""The torch device of a component, and the threading policy giga's commands set."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from giga.device import resolve_device, sleeping_idle_threads
from giga.errors import ConfigError


def test_idle_threads_sleep_unless_the_user_chose(monkeypatch):
    monkeypatch.delenv("OMP_WAIT_POLICY", raising=False)
    monkeypatch.delenv("OPENBLAS_THREAD_TIMEOUT", raising=False)
    sleeping_idle_threads()
    assert os.environ["OMP_WAIT_POLICY"] == "PASSIVE" and os.environ["OPENBLAS_THREAD_TIMEOUT"] == "18"
    monkeypatch.setenv("OMP_WAIT_POLICY", "ACTIVE")
    monkeypatch.setenv("OPENBLAS_THREAD_TIMEOUT", "28")
    sleeping_idle_threads()
    assert os.environ["OMP_WAIT_POLICY"] == "ACTIVE" and os.environ["OPENBLAS_THREAD_TIMEOUT"] == "28"


def test_giga_sets_the_policy_before_numpy_loads():
    """The libraries read the variables when they load: ``giga``'s module must not load them first."""
    code = "import sys, giga.cli.main; print(sorted({'numpy', 'torch', 'cv2'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_devices():
    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type in ("cpu", "cuda")
    with pytest.raises(ConfigError, match="not a torch device"):
        resolve_device("tpu-9")
