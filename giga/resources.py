"""What the process uses: resident memory (now, and its peak per interval and overall) and CPU time.

On Linux the kernel's high-water mark of resident memory can be reset (``/proc/self/clear_refs``),
which gives the peak of each interval of a long run rather than only of the whole run. A reset also
lowers what ``getrusage`` reports, so the overall peak is kept here and ``peak_rss_mb`` is the one
figure to ask for.
"""

from __future__ import annotations

import ctypes
import resource
import sys
import time
from pathlib import Path

_STATUS, _CLEAR_REFS = Path("/proc/self/status"), Path("/proc/self/clear_refs")
_overall_peak_mb = 0.0


def _status_mb(field: str) -> float | None:
    try:
        for line in _STATUS.read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024  # kB
    except OSError:
        return None
    return None


def rss_mb() -> float | None:
    """Resident memory now (Linux), else None."""
    return _status_mb("VmRSS")


def peak_rss_mb() -> float:
    """The highest resident memory of the process so far, in MB."""
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return max(_overall_peak_mb, rss / (1024 * 1024) if sys.platform == "darwin" else rss / 1024)


def interval_peak_mb() -> float | None:
    """The peak resident memory since the previous call (since the start on the first), then a reset
    of the kernel's mark; None where the kernel does not tell."""
    global _overall_peak_mb
    peak = _status_mb("VmHWM")
    if peak is None:
        return None
    _overall_peak_mb = max(_overall_peak_mb, peak)
    try:
        _CLEAR_REFS.write_text("5")
    except OSError:  # no reset: the next figures are peaks since the start
        pass
    return peak


def cpu_s() -> float:
    """CPU seconds of the process, all threads."""
    return time.process_time()


def release_free_memory() -> None:
    """Hand the allocator's free memory back to the system (glibc's ``malloc_trim``; nothing elsewhere).

    Tensors of ever-changing sizes (a map's per-keyframe work) leave free blocks scattered through
    the heap that glibc keeps, so a long run's resident memory would grow well beyond its data.
    """
    global _malloc_trim
    if _malloc_trim is None:
        try:
            _malloc_trim = ctypes.CDLL("libc.so.6").malloc_trim
        except (OSError, AttributeError):
            _malloc_trim = False
    if _malloc_trim:
        _malloc_trim(0)


_malloc_trim = None
