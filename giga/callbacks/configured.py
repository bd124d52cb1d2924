"""The callbacks a run's config asks for: ``logger=``, ``viewer=`` and any number under ``callbacks.NAME``.

``callbacks.NAME`` adds a callback of any installed package beside the chosen logger and viewer
(``+callbacks.rec._target_=giga.callbacks.rerun_logger.RerunLogger`` records a rerun file while
``logger=wandb`` logs); ``callbacks.NAME=null`` turns one off. Each is built from its node with what
the run can tell it, as far as its constructor takes it and its node leaves it unset: ``dir`` (the
run folder), ``run_config`` (the resolved config, handed over as data: ``_recursive_=False``, so
none of its ``_target_`` nodes is built) and ``group`` (a sweep's folder name, for its jobs).
"""

from __future__ import annotations

import importlib
import inspect
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from giga.build import instantiate, is_none
from giga.callbacks.base import Callback
from giga.errors import ConfigError

_HOW = "+callbacks.NAME._target_=package.module.Class (a giga.callbacks.base.Callback), or callbacks.NAME=null"


def check_callbacks(cfg: DictConfig) -> None:
    """Refuse, before any work, a callback entry that names no importable Callback class."""
    extra = cfg.get("callbacks")
    if extra is not None and not isinstance(extra, DictConfig):
        raise ConfigError(f"callbacks must map names to callback configs ({_HOW}), got {extra!r}")
    for key, node in _nodes(cfg):
        if not isinstance(node, DictConfig) or "_target_" not in node:
            raise ConfigError(f"{key} has no _target_: {_HOW}")
        _callback_class(key, node)


def configured_callbacks(cfg: DictConfig, run_dir: Path, run_config: dict, group: str | None) -> list[Callback]:
    """The logger, the viewer and every ``callbacks`` entry, built in that order."""
    given = {"dir": str(run_dir), "run_config": run_config, "group": group}
    out = []
    for key, node in _nodes(cfg):
        takes = inspect.signature(_callback_class(key, node)).parameters
        kwargs = {k: v for k, v in given.items() if k in takes and v is not None and node.get(k) is None}
        out.append(instantiate(node, key, _recursive_=False, _convert_="all", **kwargs))
    return out


def _nodes(cfg: DictConfig) -> list[tuple[str, Any]]:
    nodes = [("logger", cfg.get("logger")), ("viewer", cfg.get("viewer"))]
    nodes += [(f"callbacks.{name}", node) for name, node in (cfg.get("callbacks") or {}).items()]
    return [(key, node) for key, node in nodes if not is_none(node)]


def _callback_class(key: str, node: DictConfig) -> type:
    module, _, name = str(node._target_).rpartition(".")
    try:
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError) as exc:  # a misspelt module or class
        raise ConfigError(f"{key}._target_={node._target_} cannot be imported ({exc})") from None
    if not (isinstance(cls, type) and issubclass(cls, Callback)):
        raise ConfigError(f"{key}._target_={node._target_} is not a giga.callbacks.base.Callback")
    return cls
