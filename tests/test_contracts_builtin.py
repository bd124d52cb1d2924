"""Every registered component option (giga's own and every installed plugin's) runs the contract of
its interface, built from its shipped config as a run builds it: where it cannot run here, the
fallback it names is what is tested, as it is what would run."""

from __future__ import annotations

from functools import lru_cache

from giga.build import _build_group, capabilities, instantiate
from giga.interfaces import INTERFACES
from giga.plugins.catalog import list_options
from giga.testing.configs import composed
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

# Settings under which a contract's checks can fail: gates low enough that only the checks say no
# (with the shipped min_gap of 50 keyframes, a few keyframes could never hold a loop).
SETTINGS = {("loop", "dbow"): ["loop.min_gap=2", "loop.consecutive_hits=1"],
            ("loop", "gt_proximity"): ["loop.min_gap=2", "loop.max_distance_m=0.5"]}  # frames 1 m apart


@lru_cache(maxsize=1)
def _dataset_capabilities():
    return capabilities(instantiate(composed().data, "data"))


def _contract_test(group: str, name: str) -> type:
    overrides = [f"{group}={name}", *SETTINGS.get((group, name), [])]

    def make(self):
        cfg = composed(*overrides)
        component, _ = _build_group(group, cfg.get(group), name, lambda g, option: composed(f"{g}={option}")[g],
                                    _dataset_capabilities())
        return component

    return type(f"TestOption_{group}_{name}", (CONTRACTS[group],), {"make": make, "__module__": __name__})


REGISTERED = [(o.group, o.name) for o in list_options() if o.group in CONTRACTS and o.name != "none"]
for _group, _name in REGISTERED:
    _test = _contract_test(_group, _name)
    globals()[_test.__name__] = _test


def test_every_interface_has_a_contract_and_registered_options():
    assert set(CONTRACTS) == set(INTERFACES) == {group for group, _ in REGISTERED}
    assert len(REGISTERED) >= 16  # giga's own: 3 trackers, 3 depth models, 3 maps, 3 renderers, 2 loops, 2 backends
