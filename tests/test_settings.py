"""A setting is checked against its component's schema while the config composes (one sentence
naming the key, before anything is built); a group becomes its dataclass."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from giga.cli.overrides import override_problem
from giga.errors import ConfigError
from giga.settings import settings


def test_values_of_the_right_kind_compose():
    # an integer is a number; inf is how the command line writes infinity
    assert override_problem(["tracker=dfvo", "tracker.max_speed_ratio=inf", "tracker.stationary_px=0",
                             "map.lod.levels=2", "map.pages.resident_anchors=null"]) is None


@pytest.mark.parametrize("override, message", [
    ("tracker.min_matches=far", "tracker.min_matches must be an integer, got 'far'"),
    ("tracker.window.size=2.5", "tracker.window.size must be an integer, got 2.5"),
    ("tracker.min_matches=true", "tracker.min_matches must be an integer, got True"),
    ("map.loss.depth=much", "map.loss.depth must be a number, got 'much'"),
    ("map.pages.resident_anchors=1.5", "map.pages.resident_anchors must be an integer, got 1.5"),
    # YAML's spelling of infinity typed on the command line, where Hydra reads it as a string
    ("tracker.max_speed_ratio=-.inf", r"must be a number, got '-\.inf' \(on the command line write -inf: Hydra"),
    ("map.lod.levelz=2", r"map\.lod\.levelz: map\.lod has no setting levelz \(did you mean map\.lod\.levels\?\); "
                         r"its settings are voxel_sizes, bands, levels"),
])
def test_a_value_of_the_wrong_kind_or_a_key_no_setting_has_is_named(override, message):
    import re

    problem = override_problem(["tracker=dfvo", override])
    assert problem is not None and re.search(message, problem), problem


def test_a_wrong_value_inside_a_group_given_whole_is_named():
    from hydra.errors import ConfigCompositionException

    from giga.cli.overrides import _wrong_value, compose

    with pytest.raises(ConfigCompositionException) as caught:
        compose(["+tracker.scale={min_row: high}"])
    assert _wrong_value(caught.value) == "tracker.scale.min_row must be a number, got 'high'"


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
