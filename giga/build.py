"""From a composed config to a dataset and components, with every check before frame 0.

Order matters: the dataset is built first (it validates paths and files in its constructor, in
milliseconds), then the components (which may load weights). A component that cannot run on this
machine raises ``ComponentUnavailable``; when it names a fallback option, that option of the same
group is composed and built instead, and the substitution is recorded for the output and
``metrics.json``.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from omegaconf import DictConfig, OmegaConf

from giga.errors import ComponentUnavailable, ConfigError
from giga.interfaces import INTERFACES
from giga.pipeline import Components

log = logging.getLogger("giga")

#: groups in build order; "none" options are empty configs and build to None.
GROUPS = ("depth", "tracker", "map", "renderer", "loop", "backend")


@dataclass
class Fallback:
    group: str
    requested: str
    used: str
    reason: str

    def as_dict(self) -> dict[str, str]:
        return {"requested": self.requested, "used": self.used, "reason": self.reason}


@dataclass
class Built:
    dataset: Any
    components: Components
    fallbacks: list[Fallback] = field(default_factory=list)


def check_config(cfg: DictConfig) -> None:
    """Fail on missing mandatory keys and bad interpolations before anything is built."""
    missing = sorted(OmegaConf.missing_keys(cfg))
    if missing:
        hints = "; ".join(f"pass {k}=..." for k in missing)
        raise ConfigError(f"missing required config value(s) {', '.join(missing)}: {hints}")
    try:
        OmegaConf.resolve(cfg)
    except Exception as exc:
        raise ConfigError(f"config cannot be resolved: {exc}") from exc
    for group in (*GROUPS, "data"):
        node = cfg.get(group)
        if group != "data" and _is_none(node):
            continue
        if node is None or "_target_" not in node:
            raise ConfigError(f"config group {group!r} has no _target_: choose an option, e.g. {group}=none")


def _is_none(node) -> bool:
    return node is None or (isinstance(node, DictConfig) and len(node) == 0)


def instantiate(node: DictConfig, key: str, **kwargs):
    """``hydra.utils.instantiate`` with user-facing errors naming the key."""
    from hydra.errors import InstantiationException
    from hydra.utils import instantiate as hydra_instantiate

    from giga.errors import GigaError

    try:
        return hydra_instantiate(node, **kwargs)
    except InstantiationException as exc:
        cause = exc.__cause__
        if isinstance(cause, GigaError):
            raise cause from None
        if isinstance(cause, TypeError):  # unknown or missing constructor argument
            raise ConfigError(f"{key}: {cause} (target {node.get('_target_')}); check the keys of {key}") from None
        raise ConfigError(f"{key}: cannot build {node.get('_target_')}: {exc}") from exc


def build_components(
    cfg: DictConfig, choices: dict[str, str], recompose: Callable[[str, str], DictConfig]
) -> tuple[Components, list[Fallback]]:
    """Instantiate the six components; follow fallbacks through ``recompose(group, option)``."""
    built: dict[str, Any] = {}
    fallbacks: list[Fallback] = []
    for group in GROUPS:
        node = cfg.get(group)
        choice = choices.get(group, "?")
        seen = {choice}
        while True:
            if _is_none(node):
                built[group] = None
                break
            try:
                component = instantiate(node, group)
            except ComponentUnavailable as exc:
                if not exc.fallback or exc.fallback in seen:
                    raise ConfigError(f"{group}={choice} cannot run here: {exc.reason}") from None
                fallbacks.append(Fallback(group, choice, exc.fallback, exc.reason))
                log.warning("%s=%s cannot run here (%s): using %s=%s instead", group, choice, exc.reason,
                            group, exc.fallback)
                choice = exc.fallback
                seen.add(choice)
                node = recompose(group, choice)
                continue
            expected = INTERFACES[group]
            if not isinstance(component, expected):
                raise ConfigError(f"{group}: {node._target_} is not a {expected.__name__}")
            built[group] = component
            break
    if built["tracker"] is None:
        raise ConfigError("tracker cannot be none: choose tracker=gt or a real tracker")
    return Components(**built), fallbacks


def check_requirements(dataset, components: Components, choices: dict[str, str]) -> None:
    """Components that need ground truth fail now, not at frame 0, when the dataset lacks it."""
    have = {"gt_poses": dataset.has_gt_poses, "gt_depth": dataset.has_gt_depth}
    for group, component in components.items():
        for need in getattr(component, "requires", ()):
            if not have.get(need, False):
                raise ConfigError(
                    f"{group}={choices.get(group, '?')} needs {need.replace('_', ' ')}, which "
                    f"data={choices.get('data', '?')} does not have: choose another {group} option"
                )
