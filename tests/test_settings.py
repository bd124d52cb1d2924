"""A setting is checked against its parameter or group field before anything is built; a group becomes its dataclass."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from giga.errors import ConfigError
from giga.settings import check_setting_types, settings


def node(**values):
    return OmegaConf.create({"_target_": "giga.tracker.ground_truth.GroundTruthTracker", **values})


def test_values_of_the_right_kind_pass():
    # min_translation_m: float (an integer is a number), max_interval: int, a key the class lacks: left to Hydra
    check_setting_types(node(min_translation_m=3, max_interval=0, not_a_parameter="x"), "tracker")


@pytest.mark.parametrize("values, message", [
    ({"min_translation_m": "far"}, "tracker.min_translation_m must be a number, got 'far'"),
    ({"max_interval": 2.5}, "tracker.max_interval must be an integer, got 2.5"),
    ({"max_interval": True}, "tracker.max_interval must be an integer, got True"),
    # YAML's spelling of infinity typed on the command line, where Hydra reads it as a string
    ({"min_translation_m": "-.inf"}, r"must be a number, got '-\.inf' \(on the command line write -inf: Hydra"),
])
def test_a_value_of_the_wrong_kind_is_named(values, message):
    with pytest.raises(ConfigError, match=message):
        check_setting_types(node(**values), "tracker")


def test_targets_that_cannot_be_inspected_are_left_to_their_component():
    check_setting_types(OmegaConf.create({"_target_": "no.such.Class", "x": "y"}), "tracker")


def map_node(**values):
    return OmegaConf.create({"_target_": "giga.map.hash_lod.map.HashLoDMap", **values})


def test_a_group_of_settings_is_checked_key_by_key():
    check_setting_types(map_node(lod={"levels": 2, "voxel_sizes": [0.1, 1.0]}, loss={"l1": 1}), "map")
    with pytest.raises(ConfigError, match=r"map\.lod\.levelz: map\.lod has no setting levelz \(did you mean "
                                          r"map\.lod\.levels\?\); its settings are voxel_sizes, bands, levels"):
        check_setting_types(map_node(lod={"levelz": 2}), "map")
    with pytest.raises(ConfigError, match="map.loss.depth must be a number, got 'much'"):
        check_setting_types(map_node(loss={"depth": "much"}), "map")
    with pytest.raises(ConfigError, match="map.pages.resident_anchors must be an integer or null, got 1.5"):
        check_setting_types(map_node(pages={"resident_anchors": 1.5}), "map")


def test_a_group_becomes_its_dataclass_with_its_defaults_for_what_is_not_given():
    from giga.map.hash_lod.lod import LevelsOfDetail

    lod = settings(LevelsOfDetail, OmegaConf.create({"levels": 2, "voxel_sizes": [0.2, 1.0]}), "map.lod")
    assert lod == LevelsOfDetail(voxel_sizes=(0.2, 1.0), levels=2) and lod.band_slack == LevelsOfDetail().band_slack
    assert settings(LevelsOfDetail, None) == LevelsOfDetail() and settings(LevelsOfDetail, lod) is lod
    with pytest.raises(ConfigError, match="map.lod.slack: map.lod has no setting slack"):
        settings(LevelsOfDetail, {"slack": 0.1}, "map.lod")
    with pytest.raises(ConfigError, match="map.lod must be a group of settings"):
        settings(LevelsOfDetail, 3, "map.lod")


def test_a_groups_own_check_names_the_group():
    from giga.map.hash_lod.pages import Paging

    with pytest.raises(ConfigError, match="map.pages: resident_anchors must be >= 1"):
        settings(Paging, {"resident_anchors": 0}, "map.pages")


def test_a_mistyped_nested_key_on_the_command_line_is_named_with_its_spelling(tmp_path):
    from cli_helpers import run_cli

    proc = run_cli("giga", "map=hash_lod_cpu", "map.lod.levelz=1", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "map.lod.levelz: map.lod has no setting levelz (did you mean map.lod.levels?)" in proc.stderr
