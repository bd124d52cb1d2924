"""giga's config as ``giga <overrides>`` composes it, for tests that check or build options."""

from __future__ import annotations

from omegaconf import DictConfig


def composed(*overrides: str) -> DictConfig:
    from giga.cli.overrides import compose

    return compose(list(overrides))
