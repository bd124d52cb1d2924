"""giga's config as ``giga <overrides>`` composes it, for tests that check or build options."""

from __future__ import annotations

from omegaconf import DictConfig


def composed(*overrides: str) -> DictConfig:
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    with initialize_config_module("giga.conf", version_base="1.3"):
        return compose("giga", overrides=list(overrides))
