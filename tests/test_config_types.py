"""A setting's value is checked against its constructor parameter's annotation before anything is built."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from giga.config_types import check_setting_types
from giga.errors import ConfigError


def node(**values):
    return OmegaConf.create({"_target_": "giga.tracking.ground_truth.GroundTruthTracker", **values})


def test_values_of_the_right_kind_pass():
    # min_translation_m: float (an integer is a number), max_interval: int, a key the class lacks: left to Hydra
    check_setting_types(node(min_translation_m=3, max_interval=0, not_a_parameter="x"), "tracker")


@pytest.mark.parametrize("values, message", [
    ({"min_translation_m": "far"}, "tracker.min_translation_m must be a number, got 'far'"),
    ({"max_interval": 2.5}, "tracker.max_interval must be an integer, got 2.5"),
    ({"max_interval": True}, "tracker.max_interval must be an integer, got True"),
])
def test_a_value_of_the_wrong_kind_is_named(values, message):
    with pytest.raises(ConfigError, match=message):
        check_setting_types(node(**values), "tracker")


def test_targets_that_cannot_be_inspected_are_left_to_their_component():
    check_setting_types(OmegaConf.create({"_target_": "no.such.Class", "x": "y"}), "tracker")
