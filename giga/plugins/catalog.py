"""What can be selected: every config option per group, its class and the package it comes from.

Read from Hydra's config repository (giga's ``conf/`` plus every plugin's search path), so the
catalogue is exactly what ``giga group=option`` accepts. An option's summary is the opening comment
of its YAML file: the one place it is written.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from importlib.metadata import packages_distributions
from pathlib import Path

from giga.interfaces import INTERFACES

#: Options giga knows of that live in packages not on PyPI or not installed; shown with the fix.
EXTERNAL = {
    ("depth", "unidepth"): "UniDepth is not on PyPI: pip install 'unidepth @ git+https://github.com/lpiccinelli-eth/UniDepth'",
    ("renderer", "gsplat"): "needs CUDA and gsplat: pip install 'giga-slam[cuda]'",
    ("backend", "gtsam"): "pip install 'giga-slam[gtsam]'",
    ("tracker", "orbslam3"): "ORB-SLAM3 (GPL-3.0), a plugin in giga's repository: pip install ./plugins/giga-orbslam3",
}

GROUPS = ("data", *INTERFACES, "tracker/features", "logger", "viewer", "experiment")


@dataclass(frozen=True)
class Option:
    group: str
    name: str
    target: str | None  # None for "none" options and experiments
    distribution: str
    provider: str  # the search path entry that provides the file
    summary: str = ""


def _distribution_of(target: str | None, provider: str, packages: dict[str, list[str]]) -> str:
    """The distribution of the class (``packages``: importlib's top-level package -> distributions),
    else of the plugin whose search path holds the file."""
    if target:
        dists = packages.get(target.split(".", 1)[0])
        if dists:
            return dists[0]
    from giga.plugins.manager import load_plugins

    plugin = provider.removeprefix("giga-plugin:")
    return load_plugins().distributions.get(plugin, provider).split(" ")[0]


def _opening_comment(source: str, file: str) -> str:
    """The comment lines a config file starts with, as one line (Hydra's ``# @package`` left out)."""
    scheme, _, where = source.partition("://")
    try:
        if scheme == "pkg":
            text = resources.files(where.replace("/", ".")).joinpath(file).read_text(encoding="utf-8")
        else:
            text = (Path(where) / file).read_text(encoding="utf-8")
    except (OSError, ModuleNotFoundError):
        return ""
    lines = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        if not line.startswith("# @package"):
            lines.append(line.lstrip("#").strip())
    return " ".join(lines)


def list_options() -> list[Option]:
    """Every option of every group, in group then name order."""
    from hydra import initialize
    from hydra.core.global_hydra import GlobalHydra

    from giga.plugins.search_path import register_search_path

    register_search_path()
    packages = packages_distributions()  # once: it reads every installed distribution's file list
    out = []
    GlobalHydra.instance().clear()
    with initialize(version_base="1.3", config_path=None):
        loader = GlobalHydra.instance().config_loader()
        for group in GROUPS:
            for name in sorted(loader.get_group_options(group)):
                loaded = loader.repository.load_config(f"{group}/{name}")
                node = loaded.config if loaded is not None else None
                target = node.get("_target_") if node is not None and group != "experiment" else None
                provider = loaded.provider if loaded is not None else "?"
                summary = _opening_comment(loaded.path, f"{group}/{name}.yaml") if loaded is not None else ""
                out.append(Option(group, name, target, _distribution_of(target, provider, packages), provider, summary))
    GlobalHydra.instance().clear()
    return out
