"""Each component's config schema, derived from its constructor and registered in Hydra's ConfigStore.

A component's settings, their types and their defaults are written once: in its constructor's
signature and in its settings groups (frozen dataclasses, ``giga.settings``). ``schema_of`` turns
them into a structured config, and ``register_schemas`` stores one per option as
``schema/<group>/<option>``. The option's YAML names it first in its defaults list
(``- /schema/tracker/dfvo@_here_``) and holds only what it changes; Hydra then checks every key and
value, from the YAML, an experiment or the command line, against it while composing, naming the key.
"""

from __future__ import annotations

import dataclasses
import enum
import inspect
import types
import typing
from collections.abc import Iterator
from importlib import resources
from pathlib import Path
from typing import Any, Optional

from omegaconf import MISSING, OmegaConf

SCHEMA_GROUP = "schema"
_SCALARS = (bool, int, float, str)
_registered = False


def schema_name(option: str) -> str:
    """The schema an option's YAML names (``tracker/dfvo`` -> ``/schema/tracker/dfvo``)."""
    return f"/{SCHEMA_GROUP}/{option}"


def parameters(cls: type) -> dict[str, inspect.Parameter]:
    """The keyword parameters of ``cls``, following ``**kwargs`` to the base classes."""
    out: dict[str, inspect.Parameter] = {}
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        params = inspect.signature(init).parameters
        out.update({k: p for k, p in params.items() if k not in out and k != "self"
                    and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)})
        if not any(p.kind == p.VAR_KEYWORD for p in params.values()):
            break
    return out


def parameter_hints(cls: type) -> dict[str, Any]:
    """Parameter -> its annotation, over the same classes as ``parameters``; unresolvable ones left out."""
    hints: dict[str, Any] = {}
    for klass in reversed(cls.__mro__):
        init = klass.__dict__.get("__init__")
        if init is None or klass is object:
            continue
        try:
            hints.update(typing.get_type_hints(init))
        except Exception:  # an annotation naming what is not importable here: those parameters stay untyped
            pass
    return hints


def schema_of(cls: type) -> type:
    """``cls``'s settings as a structured-config dataclass: ``_target_``, then one field per parameter."""
    hints = parameter_hints(cls)
    fields: list[tuple[str, Any, Any]] = [
        ("_target_", str, dataclasses.field(default=f"{cls.__module__}.{cls.__qualname__}"))]
    for name, param in parameters(cls).items():
        default = MISSING if param.default is inspect.Parameter.empty else param.default
        if not _representable(default):
            continue  # set only from Python (an object): not a config setting
        fields.append((name, _field_type(hints.get(name, Any), default), _field(default)))
    return dataclasses.make_dataclass(f"{cls.__name__}Config", fields)


def _representable(value: Any) -> bool:
    if value is MISSING or value is None or isinstance(value, (*_SCALARS, enum.Enum)):
        return True
    if isinstance(value, (list, tuple)):
        return all(_representable(v) for v in value)
    if isinstance(value, dict):
        return all(isinstance(k, str) and _representable(v) for k, v in value.items())
    return dataclasses.is_dataclass(value) and not isinstance(value, type)


def _field_type(hint: Any, default: Any) -> Any:
    """What OmegaConf can check of ``hint``: scalars, optional scalars, lists of them, settings groups;
    anything else is ``Any`` (left to the component)."""
    if dataclasses.is_dataclass(default) or (inspect.isclass(hint) and dataclasses.is_dataclass(hint)):
        return _group_schema(hint if inspect.isclass(hint) and dataclasses.is_dataclass(hint) else type(default))
    members = typing.get_args(hint) if typing.get_origin(hint) in (typing.Union, types.UnionType) else (hint,)
    optional = type(None) in members
    members = tuple(m for m in members if m is not type(None))
    if len(members) != 1:
        return Any
    (member,) = members
    if member in _SCALARS or (inspect.isclass(member) and issubclass(member, enum.Enum)):
        checked = member
    elif typing.get_origin(member) is typing.Literal and all(isinstance(a, str) for a in typing.get_args(member)):
        checked = str  # the component checks the choice and names the valid ones
    elif typing.get_origin(member) in (tuple, list) and _sequence_of(member) is not None:
        checked = list[_sequence_of(member)]
    else:
        return Any
    return Optional[checked] if optional or default is None else checked  # noqa: UP045 (OmegaConf reads Optional)


def _sequence_of(hint: Any) -> Any:
    args = [a for a in typing.get_args(hint) if a is not Ellipsis]
    return args[0] if len(set(args)) == 1 and args[0] in _SCALARS else None


_groups: dict[type, type] = {}


def _group_schema(group: type) -> type:
    """A settings group as an unfrozen dataclass (OmegaConf makes a frozen one read-only, so that no
    override could change it), its fields typed as ``_field_type`` allows."""
    if group not in _groups:
        hints = typing.get_type_hints(group)
        fields = []
        for f in dataclasses.fields(group):
            default = f.default if f.default is not dataclasses.MISSING else (
                f.default_factory() if f.default_factory is not dataclasses.MISSING else MISSING)
            fields.append((f.name, _field_type(hints.get(f.name, Any), default), _field(default)))
        _groups[group] = dataclasses.make_dataclass(group.__name__, fields)
    return _groups[group]


def _field(default: Any) -> Any:
    if dataclasses.is_dataclass(default) or isinstance(default, (list, tuple, dict)):
        return dataclasses.field(default_factory=lambda: _plain(default))  # a new container per instance
    return dataclasses.field(default=default)


def _plain(value: Any) -> Any:
    """``value`` with its settings groups as their schemas and tuples as lists, in new containers."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return _group_schema(type(value))(**{f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)})
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def component_options() -> Iterator[tuple[str, str, Path]]:
    """(option, its ``_target_``, its file) for every option YAML on giga's and the plugins' search
    paths that names a class: the options a schema is made for (experiments and presets, which start
    from another option, are not components of their own)."""
    from giga.plugins.manager import config_search_paths

    for _, path in config_search_paths():
        scheme, _, where = path.partition("://")
        root = Path(str(resources.files(where))) if scheme == "pkg" else Path(where)
        for file in sorted(root.rglob("*.yaml")):
            option = file.relative_to(root).with_suffix("").as_posix()
            if "/" not in option or option.startswith(("experiment/", "hydra/")):
                continue
            target = OmegaConf.load(file).get("_target_")
            if isinstance(target, str):
                yield option, target, file


def register_schemas() -> None:
    """Store every component option's schema in Hydra's ConfigStore (once per process). An option
    whose class does not import here (an optional dependency) gets an empty schema: its YAML still
    composes, and the build says why it cannot run."""
    global _registered
    if _registered:
        return
    from hydra.core.config_store import ConfigStore
    from hydra.utils import get_object

    store = ConfigStore.instance()
    for option, target, _ in component_options():
        group, _, name = option.rpartition("/")
        try:
            node: Any = schema_of(get_object(target))
        except Exception:  # ImportError, or a target that names no class: the build reports it
            node = {}
        store.store(group=f"{SCHEMA_GROUP}/{group}", name=name, node=node)
    _registered = True
