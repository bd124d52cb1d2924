"""What giga's command-line tools share: a usage error is one line and exit status 2."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import Any, NoReturn

from giga.errors import GigaError


class ArgumentParser(argparse.ArgumentParser):
    """argparse, with the exit status giga gives every user error (argparse's own is also 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def run_tool(prog: str, run: Callable[[argparse.Namespace], Any], args: argparse.Namespace) -> tuple[int, Any]:
    """(0, ``run(args)``), or (2, None) once a user error has been printed as one line on stderr."""
    try:
        return 0, run(args)
    except GigaError as e:
        print(f"{prog}: error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2, None
