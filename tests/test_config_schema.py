"""One source of truth for every setting: a component's constructor and its settings groups hold the
defaults and say what each setting means; its option's YAML names the schema derived from them
(``giga.schemas``) and holds only what differs, so the object a test builds is the one that ships.

Presets (an option whose defaults list starts from a sibling, like ``hash_lod_cpu``) are departures
on purpose and are not components of their own; experiments are not components.
"""

from __future__ import annotations

import dataclasses
import importlib

import pytest
from omegaconf import OmegaConf

from giga.schemas import component_options, parameters, schema_name, schema_of
from giga.setting_docs import field_docs, parameter_docs

#: Keys whose YAML value is a policy of the config, not a default of the class, with the reason.
POLICY = {
    ("map/hash_lod", "cpu_fallback"): "the config falls back to the CPU preset; a map built in Python runs as asked",
}
OPTIONS = list(component_options())
MAX_SETTINGS = 15  # more, and a component's settings want groups of their own


def component_class(target: str):
    module, _, name = target.rpartition(".")
    try:
        return getattr(importlib.import_module(module), name)
    except ImportError as exc:  # an optional dependency (gtsam, unidepth): nothing to compare against
        pytest.skip(f"{target} does not import here: {exc}")


def by_option(cases):
    return pytest.mark.parametrize("option,target,path", cases, ids=[c[0] for c in cases])


@by_option(OPTIONS)
def test_every_component_option_starts_from_its_schema(option, target, path):
    defaults = OmegaConf.to_container(OmegaConf.load(path)).get("defaults", [])
    assert defaults[:1] == [f"{schema_name(option)}@_here_"] and defaults[-1:] == ["_self_"], defaults


@by_option(OPTIONS)
def test_a_component_yaml_holds_only_what_its_class_does_not(option, target, path):
    """Every value left is an interpolation, a mandatory ``???`` or a policy: a value equal to the
    class default is a second copy of it, and a different one a disagreement."""
    raw = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
    params = parameters(component_class(target))
    problems = []
    for key, value in raw.items():
        if key in ("_target_", "defaults") or (option, key) in POLICY:
            continue
        if key not in params:
            problems.append(f"{key}: not a parameter of {target}")
        elif not (isinstance(value, str) and (value.startswith("${") or value == "???")):
            problems.append(f"{key}: {value!r} (class default {params[key].default!r})")
    assert problems == [], f"{option}: " + "; ".join(problems)


def test_policy_keys_exist():
    for option, key in POLICY:
        assert key in next(OmegaConf.load(p) for o, _, p in OPTIONS if o == option), (option, key)


@by_option(OPTIONS)
def test_every_setting_says_what_it_means(option, target, path):
    cls = component_class(target)
    docs, params = parameter_docs(cls), parameters(cls)
    undocumented = []
    for field in dataclasses.fields(schema_of(cls)):
        if field.name == "_target_":
            continue
        if field.name not in docs:
            undocumented.append(field.name)
        group = params[field.name].default
        if dataclasses.is_dataclass(group):
            group_docs = field_docs(type(group))
            undocumented += [f"{field.name}.{f.name}" for f in dataclasses.fields(group) if f.name not in group_docs]
    assert undocumented == [], f"{target}: no comment beside " + ", ".join(undocumented)


@by_option(OPTIONS)
def test_no_component_takes_more_than_a_handful_of_settings_at_its_top_level(option, target, path):
    assert len(parameters(component_class(target))) <= MAX_SETTINGS, sorted(parameters(component_class(target)))


def test_a_schema_carries_the_class_defaults_and_its_groups_stay_overridable():
    from giga.tracker.dfvo.scale import ScaleSettings
    from giga.tracker.dfvo.tracker import DFVOTracker

    node = OmegaConf.structured(schema_of(DFVOTracker))
    assert node._target_ == "giga.tracker.dfvo.tracker.DFVOTracker" and node.min_matches == 30
    assert OmegaConf.is_missing(node, "features")  # a nested component: its own group fills it
    assert node.scale.min_row == ScaleSettings().min_row
    node.scale.min_row = 0.5  # a frozen settings group still takes overrides in its schema
    with pytest.raises(Exception, match="min_matches"):
        node.min_matches = "many"


def test_settings_are_listed_with_their_meaning(capsys):
    from giga.cli.plugins import main

    assert main(["--settings", "tracker/dfvo"]) == 0
    out = capsys.readouterr().out
    assert "tracker=dfvo: giga.tracker.dfvo.tracker.DFVOTracker" in out
    assert "  scale.min_row " in out and "only keypoints below this fraction of the image height" in out
    assert main(["--settings", "tracker/feature/sift"]) == 2
    assert "did you mean tracker/features/sift?" in capsys.readouterr().err


def test_every_run_setting_says_what_it_means_and_giga_yaml_repeats_none():
    from pathlib import Path

    from giga.interfaces import INTERFACES
    from giga.run_settings import GigaConfig

    components = {*INTERFACES, "data", "logger", "viewer"}
    undocumented = [f.name for f in dataclasses.fields(GigaConfig)
                    if f.name not in components and f.name not in field_docs(GigaConfig)]
    for name, section in vars(GigaConfig()).items():
        if dataclasses.is_dataclass(section):
            docs = field_docs(type(section))
            undocumented += [f"{name}.{f.name}" for f in dataclasses.fields(section) if f.name not in docs]
    assert undocumented == [], undocumented
    primary = OmegaConf.load(Path(__file__).parents[1] / "conf" / "giga.yaml")
    assert set(primary) == {"defaults", "hydra"} and primary.defaults[0] == "giga_schema"
