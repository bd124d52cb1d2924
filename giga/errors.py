"""The exceptions giga raises for things a user can fix.

Each carries one sentence naming the file or config key and the fix; the CLI prints it without a
traceback.
"""


class GigaError(Exception):
    """Base of every user-facing giga error."""


class ConfigError(GigaError):
    """A config key is missing or has a bad value."""


class DatasetError(GigaError):
    """A dataset folder or file is missing or malformed."""


class OutputError(GigaError):
    """The run folder cannot be written (a full disk, a read-only folder) after the run."""


class ComponentUnavailable(GigaError):
    """A component cannot run on this machine (missing weights, package or CUDA).

    ``fallback`` names the options of the same config group to try instead, nearest first; an
    option whose dataset requirements are not met (``depth=gt`` on KITTI) is passed over.
    """

    def __init__(self, reason: str, fallback: str | tuple[str, ...] | list[str] | None = None):
        super().__init__(reason)
        self.reason = reason
        self.fallbacks: tuple[str, ...] = (fallback,) if isinstance(fallback, str) else tuple(fallback or ())
