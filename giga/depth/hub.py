"""Hugging Face snapshots of the depth networks' weights: the local cache first, the hub if allowed.

A cached snapshot is used without contacting the hub, so runs are offline-safe and repeatable; only
a missing one is downloaded, and only while ``HF_HUB_OFFLINE`` is unset. Every failure becomes a
``ComponentUnavailable`` naming the repository, revision and cache folder, so the user can fetch
the weights on another machine and the builder can fall back meanwhile.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from giga.errors import ComponentUnavailable


def snapshot(
    repo_id: str, revision: str | None, patterns: Sequence[str], fallback: tuple[str, ...]
) -> tuple[Path, str]:
    """The local folder of ``repo_id`` at ``revision`` (None: main) and the commit it holds."""
    from huggingface_hub import constants, snapshot_download

    kwargs = {"repo_id": repo_id, "revision": revision, "allow_patterns": list(patterns)}
    try:
        folder = snapshot_download(**kwargs, local_files_only=True)
    except (OSError, ValueError):  # LocalEntryNotFoundError: not in the cache
        if constants.HF_HUB_OFFLINE:
            raise _missing(repo_id, revision, "HF_HUB_OFFLINE is set", fallback) from None
        try:
            folder = snapshot_download(**kwargs)
        except (OSError, ValueError) as exc:  # no connection, unknown repo or revision, gated repo
            raise _missing(repo_id, revision, f"downloading it failed ({type(exc).__name__})", fallback) from None
    return Path(folder), Path(folder).name  # the cache names snapshot folders by commit


def _missing(repo_id: str, revision: str | None, why: str, fallback: tuple[str, ...]) -> ComponentUnavailable:
    from huggingface_hub import constants

    rev = revision or "main"
    return ComponentUnavailable(
        f"the weights {repo_id}@{rev} are not in the Hugging Face cache {constants.HF_HUB_CACHE} and {why}: "
        f"run `hf download {repo_id} --revision {rev}` on a machine with internet and copy that cache here "
        "(or point HF_HUB_CACHE at one that has it)",
        fallback=fallback,
    )
