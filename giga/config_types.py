"""A setting of the wrong kind (a word where a number goes) named before anything is built.

Hydra passes a config node's values to its ``_target_`` as they are, so ``map.iterations=abc``
would reach the constructor as a string and fail wherever it is first compared or multiplied, in
words that name neither the key nor the fix. Here every scalar value is checked against the
annotation of the constructor parameter it fills (``int``, ``float``, ``bool``, ``str``, or an
optional one of them); other annotations, and parameters whose annotation cannot be resolved, are
left to the component.
"""

from __future__ import annotations

import inspect
import types
import typing
from typing import Any

from omegaconf import DictConfig, ListConfig

from giga.errors import ConfigError

_SCALARS = (bool, int, float, str)


def check_setting_types(node: DictConfig, key: str) -> None:
    """Raise ``ConfigError`` naming ``key.setting`` when a value cannot be what its parameter takes."""
    target = node.get("_target_") if isinstance(node, DictConfig) else None
    if not isinstance(target, str):
        return
    hints = _parameter_types(target)
    for name, value in node.items():
        if isinstance(value, DictConfig):  # a nested component (tracker.features)
            check_setting_types(value, f"{key}.{name}")
        elif name in hints and not isinstance(value, ListConfig) and not _fits(value, hints[name]):
            raise ConfigError(f"{key}.{name} must be {_describe(hints[name])}, got {value!r}")


def _parameter_types(target: str) -> dict[str, tuple[type, ...]]:
    """Parameter -> the scalar types it takes (None among them when optional), where known."""
    from hydra.utils import get_object

    try:
        obj = get_object(target)
        function = obj.__init__ if inspect.isclass(obj) else obj
        hints = typing.get_type_hints(function)
    except Exception:  # an unknown target or an annotation that names what is not importable here
        return {}
    out = {}
    for name, hint in hints.items():
        members = typing.get_args(hint) if typing.get_origin(hint) in (typing.Union, types.UnionType) else (hint,)
        if all(m in _SCALARS or m is type(None) for m in members):
            out[name] = members
    return out


def _fits(value: Any, allowed: tuple[type, ...]) -> bool:
    if value is None:
        return type(None) in allowed
    if isinstance(value, bool):  # a bool is an int to Python, never to a setting
        return bool in allowed
    if isinstance(value, int):
        return int in allowed or float in allowed
    return any(isinstance(value, t) for t in allowed if t is not type(None))


def _describe(allowed: tuple[type, ...]) -> str:
    names = {bool: "true or false", int: "an integer", float: "a number", str: "a string", type(None): "null"}
    return " or ".join(names[t] for t in allowed)
