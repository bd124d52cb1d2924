"""``map=hash_lod`` is the paper's map exactly; the CPU preset departs from it only by named settings.

AUTHORS holds the authors' map defaults as ../shared/REFERENCE.md gives them ("Defaults the authors
ship"), key by key of giga's config.
"""

from __future__ import annotations

from omegaconf import OmegaConf

from giga.testing.configs import composed

AUTHORS = {
    "map.lod.voxel_sizes": [0.1, 0.25, 1.0, 5.0, 25.0],
    "map.lod.bands": [20.0, 40.0, 80.0, 160.0],
    "map.lod.levels": None,  # all five
    "map.lod.band_slack": 0.05,
    "map.decoder.n_offsets": 24,
    "map.decoder.feature_dim": 32,
    "map.decoder.appearance_dim": 64,
    "map.decoder.initial_opacity": 0.1,
    "map.decoder.base_color": False,  # colour from the MLP alone
    "map.insertion.pixel_subsample": 26,
    "map.insertion.patch_offsets": False,  # zero offsets, log(voxel size) scales
    "map.insertion.coverage_alpha": 0.0,  # every new voxel
    "map.render_width": 480,
    "map.iterations": 100,
    "map.loss.l1": 0.95,
    "map.loss.depth": 0.05,
    "map.loss.isotropy": 10.0,
    "map.lr.offset": 0.01,
    "map.lr.offset_final": 1e-4,
    "map.lr.feature": 0.0075,
    "map.lr.scaling": 0.007,
    "map.lr.mlp_opacity": 0.002,
    "map.lr.mlp_covariance": 0.004,
    "map.lr.mlp_color": 0.008,
    "map.lr.appearance": 0.05,
    "map.lr.exposure": 0.01,
    "map.pages.resident_anchors": None,  # every anchor in memory
    "pipeline.window_recent": 4,
    "pipeline.window_random": 2,
}

#: What the CPU preset changes, each a named setting: the step budget and giga's additions.
CPU_DEPARTURES = {
    "map.iterations": 2,
    "map.refine_iterations": 150,
    "map.insertion.coverage_alpha": 0.5,
    "map.insertion.patch_offsets": True,
    "map.decoder.base_color": True,
    "map.decoder.initial_opacity": 0.5,
    "map.lr.exposure": 0.001,
    "map.cpu_fallback": None,
}


def flat(node, prefix: str) -> dict:
    out = {}
    for key, value in OmegaConf.to_container(node, resolve=True).items():
        out.update(flat_value(value, f"{prefix}.{key}"))
    return out


def flat_value(value, key: str) -> dict:
    if isinstance(value, dict):
        return {k: v for name, sub in value.items() for k, v in flat_value(sub, f"{key}.{name}").items()}
    return {key: value}


def test_the_paper_map_is_the_authors_key_by_key():
    cfg = composed("map=hash_lod", "map.cpu_fallback=null")
    settings = {**flat(cfg.map, "map"), **flat(cfg.pipeline, "pipeline")}
    assert {k: settings[k] for k in AUTHORS} == AUTHORS


def test_the_cpu_preset_departs_only_by_its_named_settings():
    paper = flat(composed("map=hash_lod").map, "map")
    cpu = flat(composed("map=hash_lod_cpu").map, "map")
    assert {k: cpu[k] for k in paper if paper[k] != cpu[k]} == CPU_DEPARTURES
