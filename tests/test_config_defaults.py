"""One source of truth for every default: each option's YAML agrees with its class's signature.

A YAML value that differs from the Python default means the object a test builds is not the one
that ships. Presets (an option whose defaults list starts from a sibling, like ``hash_lod_cpu``)
are departures on purpose and are not compared; experiments are not components.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import math
from pathlib import Path

import pytest
from omegaconf import OmegaConf

CONF = Path(__file__).parents[1] / "conf"

#: Keys whose YAML value is a policy of the config, not a default of the class, with the reason.
POLICY = {
    ("map/hash_lod", "cpu_fallback"): "the config falls back to the CPU preset; a map built in Python runs as asked",
}


def base_options() -> list[Path]:
    out = []
    for path in sorted(CONF.rglob("*.yaml")):
        option = path.relative_to(CONF).with_suffix("").as_posix()
        if option.startswith("experiment/") or "/" not in option:
            continue
        raw = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
        inherits = [d for d in raw.get("defaults", []) if d != "_self_" and not isinstance(d, dict)]
        if "_target_" in raw and not inherits:
            out.append(path)
    return out


def parameters(cls) -> dict[str, inspect.Parameter]:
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


def same(yaml_value, default) -> bool:
    if isinstance(default, tuple):
        default = list(default)
    if isinstance(yaml_value, float) and isinstance(default, (int, float)) and not isinstance(default, bool):
        return yaml_value == default or (math.isinf(yaml_value) and math.isinf(default) and
                                         (yaml_value > 0) == (default > 0))
    return type(yaml_value) is type(default) and yaml_value == default or (yaml_value is None and default is None)


def disagreements(raw: dict, params: dict, owner: str, option: str) -> list[str]:
    """Each YAML value against its default; a group (a dataclass default) key by key against its fields."""
    problems = []
    for key, value in raw.items():
        if key in ("_target_", "defaults") or (option, key) in POLICY:
            continue
        if key not in params:
            problems.append(f"{key}: not a parameter of {owner}")
            continue
        default = params[key].default
        if dataclasses.is_dataclass(default) and isinstance(value, dict):
            fields = {f.name: _Field(getattr(default, f.name)) for f in dataclasses.fields(default)}
            problems += [f"{key}.{p}" for p in disagreements(value, fields, type(default).__name__, option)]
            continue
        interpolated = isinstance(value, str) and value.startswith("${")
        if default is not inspect.Parameter.empty and not interpolated and not same(value, default):
            problems.append(f"{key}: YAML {value!r}, {owner} {default!r}")
    return problems


class _Field:
    """A dataclass field's default, as ``inspect.Parameter`` holds one."""

    def __init__(self, default):
        self.default = default


@pytest.mark.parametrize("path", base_options(), ids=lambda p: p.relative_to(CONF).with_suffix("").as_posix())
def test_every_yaml_value_is_its_class_default(path):
    option = path.relative_to(CONF).with_suffix("").as_posix()
    raw = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
    module, _, name = raw["_target_"].rpartition(".")
    try:
        cls = getattr(importlib.import_module(module), name)
    except ImportError as exc:  # an optional dependency (gtsam, unidepth): nothing to compare against
        pytest.skip(f"{raw['_target_']} does not import here: {exc}")
    problems = disagreements(raw, parameters(cls), name, option)
    assert problems == [], f"{option}: " + "; ".join(problems)


def test_policy_keys_exist():
    for option, key in POLICY:
        assert key in OmegaConf.load(CONF / f"{option}.yaml"), (option, key)


MAX_SETTINGS = 15  # more, and a component's settings want groups of their own


@pytest.mark.parametrize("path", base_options(), ids=lambda p: p.relative_to(CONF).with_suffix("").as_posix())
def test_no_component_takes_more_than_a_handful_of_settings_at_its_top_level(path):
    raw = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
    module, _, name = raw["_target_"].rpartition(".")
    try:
        cls = getattr(importlib.import_module(module), name)
    except ImportError as exc:
        pytest.skip(f"{raw['_target_']} does not import here: {exc}")
    assert len(parameters(cls)) <= MAX_SETTINGS, sorted(parameters(cls))
