"""``logger=wandb``: Weights & Biases logging, offline unless the user asks for online.

Offline runs land in ``<run dir>/wandb`` and can be uploaded later with ``wandb sync``. A run is
named after its folder and carries the run's resolved config, and the jobs of a sweep (``-m``) are
one group, named after the sweep's folder, unless ``logger.group`` names another; its wandb id is kept in the folder
(``wandb_id.txt``), so that ``giga resume=RUN_DIR`` goes on logging into the same wandb run.
"""

from __future__ import annotations

import secrets
from pathlib import Path
from typing import Any

from giga.callbacks.base import Callback
from giga.errors import ComponentUnavailable, ConfigError

ID_FILE = "wandb_id.txt"  # in the run folder


class WandbLogger(Callback):
    def __init__(self, project: str = "giga", mode: str = "offline", entity: str | None = None,
                 tags: list[str] | tuple = (), log_every: int = 10, group: str | None = None, dir: str | None = None,
                 run_config: dict[str, Any] | None = None):
        if mode not in ("offline", "online", "disabled"):
            raise ConfigError(f"logger.mode must be offline, online or disabled, got {mode!r}")
        try:
            import wandb
        except ImportError as exc:
            raise ComponentUnavailable("logger=wandb needs the wandb package: pip install 'giga-slam[wandb]'") from exc
        self._wandb = wandb
        self.settings = dict(project=project, mode=mode, entity=entity, tags=list(tags), group=group, dir=dir,
                             config=run_config, name=Path(dir).name if dir else None)
        self.log_every = max(1, int(log_every))
        self.run = None

    def on_run_start(self, result) -> None:
        self.run = self._wandb.init(**self.settings, **self._identity(), reinit="finish_previous")

    def _identity(self) -> dict:
        """The wandb run this giga run logs into: the one its folder names, else a new one."""
        if not self.settings["dir"]:
            return {}
        path = Path(self.settings["dir"]) / ID_FILE
        if path.is_file():
            return {"id": path.read_text().strip(), "resume": "allow"}
        run_id = secrets.token_hex(4)  # wandb's id alphabet, any 8 of it
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(run_id + "\n")
        return {"id": run_id}

    def on_frame(self, result, record) -> None:
        n = len(result.frames)
        if n % self.log_every:
            return
        row = {"frames": n, "keyframes": len(result.keyframes), "loops": len(result.loops)}
        row.update({k: v for k, v in record.diagnostics.items() if isinstance(v, (int, float))})
        if result.map_stats:
            row.update({f"map/{k}": v for k, v in result.map_stats[-1].items() if isinstance(v, (int, float))})
        self.run.log(row, step=n)

    def on_metrics(self, metrics: dict) -> None:
        if self.run is not None:
            self.run.summary.update({k: v for k, v in metrics.items() if isinstance(v, (int, float, str))})

    def close(self) -> None:
        if self.run is not None:
            self.run.finish()
            self.run = None
