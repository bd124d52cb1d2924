"""``logger=wandb``: Weights & Biases logging, offline unless the user asks for online.

Offline runs land in ``<run dir>/wandb`` and can be uploaded later with ``wandb sync``. A run is
named after its folder and carries the run's resolved config. It logs the tracker's figures every
``log_every`` frames and the map's at every keyframe; at the end, the run's figures as its summary
and the trajectory and the evaluation's renders as images. The jobs of a sweep (``-m``) are one
group, named after the sweep's folder (``logger.group`` names another). The wandb id is kept in the
run folder (``wandb_id.txt``), so that ``giga resume=RUN_DIR`` goes on logging into the same run.
"""

from __future__ import annotations

import secrets
from pathlib import Path
from typing import Any

from giga.callbacks.base import Callback
from giga.errors import ComponentUnavailable, ConfigError

ID_FILE = "wandb_id.txt"  # in the run folder


class WandbLogger(Callback):
    def __init__(
        self,
        project: str = "giga",  # the wandb project
        mode: str = "offline",  # offline (upload later with `wandb sync`) | online | disabled
        entity: str | None = None,  # the wandb user or team; null: the account's default
        tags: list[str] | tuple = (),  # tags of the wandb run
        log_every: int = 10,  # the tracker's figures every this many frames (and at every keyframe)
        group: str | None = None,  # the wandb group; null: a sweep's jobs are grouped by the sweep folder's name
        # the run folder: wandb's files, the run's name and its wandb id (wandb_id.txt) for a resume; the run sets it
        dir: str | None = None,
        run_config: dict[str, Any] | None = None,  # the resolved config, the wandb run's config; the run sets it
    ):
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
        if n % self.log_every and not record.is_keyframe:
            return
        row = {"frames": n, "keyframes": len(result.keyframes), "loops": len(result.loops),
               "keyframe": int(record.is_keyframe), "tracking_lost": int(record.tracking_lost)}
        row.update({k: v for k, v in record.diagnostics.items() if isinstance(v, (int, float))})
        if record.is_keyframe and result.map_stats:  # the map's step for this keyframe
            row.update({f"map/{k}": v for k, v in result.map_stats[-1].items() if isinstance(v, (int, float))})
        self.run.log(row, step=n)

    def on_metrics(self, metrics: dict) -> None:
        """The run's figures as the wandb run's summary, and its pictures (the trajectory, the
        evaluation's renders beside their frames) as images."""
        if self.run is None:
            return
        self.run.summary.update({k: v for k, v in metrics.items() if isinstance(v, (int, float, str))})
        folder = Path(self.settings["dir"]) if self.settings["dir"] else None
        if folder is None:
            return
        pictures = {"trajectory": [folder / "trajectory.png"], "renders": sorted((folder / "renders").glob("*.png"))}
        images = {key: [self._wandb.Image(str(p), caption=p.stem) for p in paths if p.is_file()]
                  for key, paths in pictures.items()}
        if any(images.values()):
            self.run.log({key: value for key, value in images.items() if value})

    def close(self) -> None:
        if self.run is not None:
            self.run.finish()
            self.run = None
