"""Every component option giga registers runs the contract of its interface, built from its shipped
config as a run builds it: where it cannot run here, the fallback it names is what is tested, as it
is what would run. (Each plugin runs the same on its own options: giga.testing.registered.)"""

from __future__ import annotations

from giga.interfaces import INTERFACES
from giga.testing.registered import CONTRACTS, contract_tests, registered_options

# Settings under which a contract's checks can fail: gates low enough that only the checks say no
# (with the shipped min_gap of 50 keyframes, a few keyframes could never hold a loop).
SETTINGS = {("loop", "dbow"): ["loop.min_gap=2", "loop.consecutive_hits=1"],
            ("loop", "gt_proximity"): ["loop.min_gap=2", "loop.max_distance_m=0.5"]}  # frames 1 m apart

globals().update(contract_tests("giga-slam", SETTINGS))


def test_every_interface_has_a_contract_and_registered_options():
    registered = registered_options("giga-slam")
    assert set(CONTRACTS) == set(INTERFACES) == {group for group, _ in registered}
    assert len(registered) >= 16  # 3 trackers, 3 depth models, 3 maps, 3 renderers, 2 loops, 2 backends
