"""Every option of every group composes, and every component option builds here (or falls back to
one that does, saying why): a YAML that names a wrong class or key fails in this test, not in a
user's run."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from giga.build import build_option, capabilities, instantiate
from giga.interfaces import INTERFACES
from giga.plugins.catalog import list_options
from giga.testing.configs import composed

OPTIONS = list_options()


def options(group: str) -> list[str]:
    return [o.name for o in OPTIONS if o.group == group]


@pytest.mark.parametrize("group,name", [(o.group, o.name) for o in OPTIONS if o.group != "experiment"],
                         ids=lambda v: v)
def test_every_option_composes(group, name):
    cfg = composed(f"{group}={name}")
    node = OmegaConf.select(cfg, group.replace("/", "."))
    assert name == "none" or "_target_" in node, f"{group}={name} composes to no class"


@pytest.mark.parametrize("name", options("experiment"))
def test_every_experiment_composes(name):
    assert composed(f"+experiment={name}") is not None


@pytest.fixture(scope="module")
def dataset():
    return instantiate(composed().data, "data")


def component_cases() -> list[tuple[str, str, list[str]]]:
    """(group, option, overrides): every option of every component group, and every feature backend
    under the DFVO tracker."""
    cases = [(group, name, [f"{group}={name}"]) for group in INTERFACES for name in options(group)]
    return cases + [("tracker", name, ["tracker=dfvo", f"tracker/features={name}"])
                    for name in options("tracker/features")]


@pytest.mark.parametrize("group,name,overrides", component_cases(), ids=lambda v: "-".join(v) if isinstance(v, list)
                         else v)
def test_every_component_option_builds_or_falls_back(group, name, overrides, dataset):
    cfg = composed(*overrides)
    component, fallback = build_option(group, name, cfg, lambda g, option: composed(f"{g}={option}")[g],
                                       capabilities(dataset))
    try:
        if name == "none":
            assert component is None
        else:
            assert isinstance(component, INTERFACES[group])
            if fallback is not None:  # what cannot run here says why and names what ran instead
                assert fallback.reason and fallback.used != name
    finally:
        if component is not None:
            component.close()
