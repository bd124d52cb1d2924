"""The paper's published figures (``paper_tables.yaml``) beside a sweep's: which row of which table a job is.

A job names its table with ``eval.paper_table`` (an experiment sets it) and is matched to the
table's row by the table's ``match`` keys, looked up as the job's command-line overrides, its
config-group choices, then its composed config: all read from the job's ``.hydra`` files as data.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import yaml

from giga.errors import DatasetError
from giga.eval.run_folder import figure_of


@dataclass(frozen=True)
class PaperTable:
    name: str
    caption: str
    source: str
    match: tuple[str, ...]
    figures: tuple[str, ...]
    rows: tuple[dict, ...]

    def row_for(self, setting: Callable[[str], str | None]) -> dict | None:
        """The paper's row whose ``match`` settings equal the job's (``setting(key)``, compared as text), if any."""
        values = {key: setting(key) for key in self.match}
        for row in self.rows:
            if all(values[key] is not None and str(row[key]) == str(values[key]) for key in self.match):
                return row
        return None


@lru_cache(maxsize=1)
def paper_tables() -> dict[str, PaperTable]:
    text = resources.files("giga.eval").joinpath("paper_tables.yaml").read_text(encoding="utf-8")
    return {name: PaperTable(name, t["caption"], t["source"], tuple(t["match"]), tuple(t["figures"]),
                             tuple(t["rows"])) for name, t in yaml.safe_load(text).items()}


def paper_table(name: str) -> PaperTable:
    tables = paper_tables()
    if name not in tables:
        raise DatasetError(f"{name!r} is not one of the paper's tables (eval.paper_table, --paper): "
                           f"{', '.join(tables)}")
    return tables[name]


def job_settings(job: Path, overrides: dict[str, str]) -> Callable[[str], str | None]:
    """A lookup of ``job``'s settings by key: its override, else its config-group choice, else its config
    value (``.hydra/hydra.yaml`` and ``config.yaml`` read once, as data)."""
    choices = _read(job / ".hydra" / "hydra.yaml").get("hydra", {}).get("runtime", {}).get("choices", {})
    config = _read(job / ".hydra" / "config.yaml")

    def value(key: str) -> str | None:
        if key in overrides:
            return overrides[key]
        return choices[key] if key in choices else figure_of(config, key)

    return value


def _read(path: Path) -> dict:
    if not path.is_file():
        return {}
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as e:
        raise DatasetError(f"{path} cannot be read ({e}): it is not a Hydra file giga wrote") from None
    return data if isinstance(data, dict) else {}
