"""A component's settings groups: frozen dataclasses whose fields hold the group's only defaults.

A constructor takes its scalar settings as keyword parameters and each group of related ones
(``map.loss``, ``tracker.scale``) as a frozen dataclass. From a config a group arrives as a mapping
(Hydra passes a DictConfig, already checked against the component's schema, ``giga.schemas``);
``settings`` turns it into its dataclass, and checks the keys of one given in Python.
"""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Mapping
from typing import Any, TypeVar

from omegaconf import DictConfig, OmegaConf

from giga.errors import ConfigError

T = TypeVar("T")


def settings(group: type[T], value: T | Mapping[str, Any] | None, key: str = "") -> T:
    """``value`` as the dataclass ``group`` (None: its defaults); lists become tuples, as the defaults are."""
    if isinstance(value, group):
        return value
    if value is None:
        return group()
    if isinstance(value, DictConfig):
        value = OmegaConf.to_container(value, resolve=True)
    name = key or group.__name__
    if not isinstance(value, Mapping):
        raise ConfigError(f"{name} must be a group of settings ({', '.join(_field_names(group))}), got {value!r}")
    for field in value:
        if field not in _field_names(group):
            raise ConfigError(_unknown(name, str(field), _field_names(group)))
    try:
        return group(**{k: tuple(v) if isinstance(v, list) else v for k, v in value.items()})
    except ValueError as exc:  # the group's own check of its values
        raise ConfigError(f"{name}: {exc}") from None


def _field_names(group: type) -> list[str]:
    return [f.name for f in dataclasses.fields(group)]


def _unknown(key: str, name: str, names: list[str]) -> str:
    close = difflib.get_close_matches(name, names, 3)
    hint = f" (did you mean {' or '.join(f'{key}.{c}' for c in close)}?)" if close else ""
    return f"{key}.{name}: {key} has no setting {name}{hint}; its settings are {', '.join(names)}"
