"""giga's own config options, registered through the same hook as any third-party plugin's."""

from __future__ import annotations

from giga.plugins import hookimpl


@hookimpl
def giga_config_search_paths() -> list[str]:
    return ["pkg://giga.conf"]
