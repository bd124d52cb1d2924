"""A component's settings: groups of them as frozen dataclasses, and every value checked before a build.

A constructor takes its scalar settings as keyword parameters and each group of related ones
(``map.loss``, ``tracker.scale``) as a frozen dataclass, whose fields hold the group's only
defaults. From a config a group arrives as a mapping (Hydra passes a DictConfig); ``settings``
turns it into its dataclass.

Hydra passes a node's values to its ``_target_`` as they are, so ``map.iterations=abc`` would
reach the constructor as a string and fail wherever it is first compared or multiplied, in words
that name neither the key nor the fix. ``check_setting_types`` checks every scalar value against
the annotation of the parameter or group field it fills (``int``, ``float``, ``bool``, ``str``, or
an optional one of them), and every key of a group against the group's fields, naming the full key;
other annotations, and parameters whose annotation cannot be resolved, are left to the component.
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

from omegaconf import DictConfig, ListConfig, OmegaConf

from giga.errors import ConfigError

_SCALARS = (bool, int, float, str)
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


def check_setting_types(node: DictConfig, key: str) -> None:
    """Raise ``ConfigError`` naming ``key.setting`` when a value cannot be what its parameter takes."""
    target = node.get("_target_") if isinstance(node, DictConfig) else None
    if not isinstance(target, str):
        return
    _check_values(node, _parameter_hints(target), key)


def _check_values(node: DictConfig, hints: dict[str, Any], key: str) -> None:
    for name, value in node.items():
        hint = hints.get(name)
        if isinstance(value, DictConfig):
            if _is_group(hint):
                _check_group(value, hint, f"{key}.{name}")
            else:  # a nested component (tracker.features)
                check_setting_types(value, f"{key}.{name}")
        elif hint is not None and not isinstance(value, ListConfig):
            allowed = _scalar_types(hint)
            if allowed and not _fits(value, allowed):
                spelling = _spelling(value, allowed)
                raise ConfigError(f"{key}.{name} must be {_describe(allowed)}, got {value!r}{spelling}")


def _check_group(node: DictConfig, group: type, key: str) -> None:
    names = _field_names(group)
    for name in node:
        if name not in names:
            raise ConfigError(_unknown(key, str(name), names))
    _check_values(node, typing.get_type_hints(group), key)


def _parameter_hints(target: str) -> dict[str, Any]:
    """Parameter -> its annotation, where it can be resolved."""
    from hydra.utils import get_object

    try:
        obj = get_object(target)
        return typing.get_type_hints(obj.__init__ if inspect.isclass(obj) else obj)
    except Exception:  # an unknown target or an annotation that names what is not importable here
        return {}


def _is_group(hint: Any) -> bool:
    return inspect.isclass(hint) and dataclasses.is_dataclass(hint)


def _field_names(group: type) -> list[str]:
    return [f.name for f in dataclasses.fields(group)]


def _unknown(key: str, name: str, names: list[str]) -> str:
    close = difflib.get_close_matches(name, names, 3)
    hint = f" (did you mean {' or '.join(f'{key}.{c}' for c in close)}?)" if close else ""
    return f"{key}.{name}: {key} has no setting {name}{hint}; its settings are {', '.join(names)}"


def _scalar_types(hint: Any) -> tuple[type, ...]:
    """The scalar types ``hint`` takes (None among them when optional); () for any other annotation."""
    members = typing.get_args(hint) if typing.get_origin(hint) in (typing.Union, types.UnionType) else (hint,)
    return members if all(m in _SCALARS or m is type(None) for m in members) else ()


def _fits(value: Any, allowed: tuple[type, ...]) -> bool:
    if value is None:
        return type(None) in allowed
    if isinstance(value, bool):  # a bool is an int to Python, never to a setting
        return bool in allowed
    if isinstance(value, int):
        return int in allowed or float in allowed
    return any(isinstance(value, t) for t in allowed if t is not type(None))


def _spelling(value: Any, allowed: tuple[type, ...]) -> str:
    """YAML writes infinity .inf, which Hydra's command line reads as a string: say how it is written there."""
    if float in allowed and isinstance(value, str) and value.lower().lstrip("+-") in (".inf", ".nan"):
        return f" (on the command line write {value.replace('.', '')}: Hydra reads {value} there as a string)"
    return ""


def _describe(allowed: tuple[type, ...]) -> str:
    names = {bool: "true or false", int: "an integer", float: "a number", str: "a string", type(None): "null"}
    return " or ".join(names[t] for t in allowed)
