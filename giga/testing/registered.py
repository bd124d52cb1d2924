"""giga's contract tests for every registered option of a distribution, built as a run builds it.

One line in a plugin's test module runs the contract of its interface on every option the package
registers (its YAML files), each built from its shipped config by the code a run uses, so a
config that does not build fails here, not in a user's run::

    from giga.testing.registered import contract_tests

    globals().update(contract_tests("my-giga-plugin"))

Where an option cannot run on the machine, the fallback it names is what is tested, as that is what
a run would use.
"""

from __future__ import annotations

from functools import lru_cache

from giga.testing.contracts import (
    BackendContract,
    DepthModelContract,
    LoopDetectorContract,
    MapContract,
    RendererContract,
    TrackerContract,
)

CONTRACTS = {"depth": DepthModelContract, "tracker": TrackerContract, "map": MapContract,
             "renderer": RendererContract, "loop": LoopDetectorContract, "backend": BackendContract}


def registered_options(distribution: str) -> list[tuple[str, str]]:
    """(group, option) of every component option that ``distribution`` provides."""
    from giga.plugins.catalog import list_options

    return [(o.group, o.name) for o in list_options()
            if o.group in CONTRACTS and o.name != "none" and o.distribution == distribution]


@lru_cache(maxsize=1)
def _dataset_capabilities():
    from giga.build import capabilities, instantiate
    from giga.testing.configs import composed

    return capabilities(instantiate(composed().data, "data"))


def contract_test(group: str, name: str, overrides: tuple[str, ...] = ()) -> type:
    """The contract test class of option ``group=name``, built with ``overrides`` on top of its config."""
    from giga.build import build_option
    from giga.testing.configs import composed

    def make(self):
        component, _ = build_option(group, name, composed(f"{group}={name}", *overrides),
                                    lambda g, option: composed(f"{g}={option}")[g], _dataset_capabilities())
        return component

    return type(f"TestOption_{group}_{name}", (CONTRACTS[group],), {"make": make, "__module__": __name__})


def contract_tests(distribution: str, overrides: dict[tuple[str, str], list[str]] | None = None) -> dict[str, type]:
    """Contract test classes, by name, for every option ``distribution`` registers (none: an error).

    ``overrides`` maps ``(group, option)`` to config overrides under which the checks can fail
    (gates low enough that a short sequence can pass them).
    """
    options = registered_options(distribution)
    if not options:
        raise LookupError(f"{distribution} registers no component option: is it installed, with a `giga` entry point "
                          "whose giga_config_search_paths hook returns its conf/ folder?")
    classes = [contract_test(g, n, tuple((overrides or {}).get((g, n), ()))) for g, n in options]
    return {cls.__name__: cls for cls in classes}
