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
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig, OmegaConf

from giga.errors import ComponentUnavailable, ConfigError
from giga.interfaces import INTERFACES
from giga.pipeline import Components

log = logging.getLogger("giga")

#: groups in build order (the interfaces' pipeline order); "none" options are empty configs and build to None.
GROUPS = tuple(INTERFACES)


@dataclass
class Fallback:
    group: str
    requested: str
    used: str
    reason: str

    def as_dict(self) -> dict[str, str]:
        return {"requested": self.requested, "used": self.used, "reason": self.reason}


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
        if group != "data" and is_none(node):
            continue
        if node is None or "_target_" not in node:
            raise ConfigError(f"config group {group!r} has no _target_: choose an option, e.g. {group}=none")
    from giga.eval.trajectory import ALIGNMENTS

    alignment = cfg.eval.alignment
    if alignment not in ALIGNMENTS:  # checked now: the evaluation comes after the whole run
        raise ConfigError(f"eval.alignment must be one of {', '.join(ALIGNMENTS)}, got {alignment!r}")
    from giga.eval.metrics_file import unknown_figure

    objective = cfg.eval.objective
    if objective and (problem := unknown_figure(str(objective))):
        raise ConfigError(f"eval.objective: {problem}")


def is_none(node) -> bool:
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
        while isinstance(cause, InstantiationException):  # nested configs (tracker/features) wrap twice
            cause = cause.__cause__
        if isinstance(cause, GigaError):
            raise cause from None
        if isinstance(cause, TypeError):  # unknown or missing constructor argument
            raise ConfigError(f"{key}: {cause} (target {node.get('_target_')}); check the keys of {key}") from None
        raise ConfigError(f"{key}: cannot build {node.get('_target_')}: {exc}") from exc


def build_components(
    cfg: DictConfig, choices: dict[str, str], recompose: Callable[[str, str], DictConfig], dataset
) -> tuple[Components, list[Fallback]]:
    """Instantiate the six components; follow fallbacks through ``recompose(group, option)``."""
    have = capabilities(dataset)
    built: dict[str, Any] = {}
    fallbacks: list[Fallback] = []
    for group in GROUPS:
        built[group], fallback = _build_group(group, cfg.get(group), choices.get(group, "?"), recompose, have)
        if fallback is not None:
            fallbacks.append(fallback)
            log.warning("%s=%s cannot run here (%s): using %s=%s instead", group, fallback.requested,
                        fallback.reason, group, fallback.used)
    if built["tracker"] is None:
        raise ConfigError("tracker cannot be none: choose tracker=gt or a real tracker")
    return Components(**built), fallbacks


def build_option(group: str, option: str, cfg: DictConfig, recompose: Callable[[str, str], DictConfig],
                 have: dict[str, bool]) -> tuple[Any, Fallback | None]:
    """The component of ``group=option`` from the composed ``cfg`` as a run builds it, and the fallback
    taken (None: the option itself runs here)."""
    return _build_group(group, cfg.get(group), option, recompose, have)


def _build_group(group, node, requested, recompose, have) -> tuple[Any, Fallback | None]:
    """The component of one group, walking the fallback chain when one is unavailable."""
    choice, tried, reasons = requested, {requested}, []
    while True:
        if is_none(node):
            component = None
            break
        try:
            component = instantiate(node, group)
            break
        except ComponentUnavailable as exc:
            reasons.append(exc.reason)
            for option in exc.fallbacks:
                if option in tried:
                    continue
                tried.add(option)
                candidate = recompose(group, option)
                unmet = _unmet(candidate, have)
                if unmet:
                    reasons.append(f"{group}={option} skipped: the dataset has no {unmet}")
                    continue
                choice, node = option, candidate
                break
            else:
                raise ConfigError(f"{group}={requested} cannot run here: {'; '.join(reasons)}") from None
    if component is not None and not isinstance(component, INTERFACES[group]):
        raise ConfigError(f"{group}: {node._target_} is not a {INTERFACES[group].__name__}")
    fallback = Fallback(group, requested, choice, "; ".join(reasons)) if choice != requested else None
    return component, fallback


def capabilities(dataset) -> dict[str, bool]:
    return {"gt_poses": dataset.has_gt_poses, "gt_depth": dataset.has_gt_depth}


def _missing(component_or_class, have: dict[str, bool]) -> str | None:
    """The first dataset capability a component (or its class) ``requires`` that ``have`` lacks, in words."""
    return next((need.replace("_", " ") for need in getattr(component_or_class, "requires", ())
                 if not have.get(need, False)), None)


def _unmet(node, have: dict[str, bool]) -> str | None:
    """What the dataset lacks for the class an option names."""
    from hydra.utils import get_class

    return None if is_none(node) else _missing(get_class(node._target_), have)


def check_requirements(dataset, components: Components, choices: dict[str, str]) -> None:
    """Components that need ground truth fail now, not at frame 0, when the dataset lacks it."""
    have = capabilities(dataset)
    for group, component in components.items():
        missing = _missing(component, have)
        if missing:
            raise ConfigError(f"{group}={choices.get(group, '?')} needs {missing}, which "
                              f"data={choices.get('data', '?')} does not have: choose another {group} option")
