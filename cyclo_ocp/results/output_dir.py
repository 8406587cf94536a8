"""An output folder that is written completely or not at all, and never eats a user's files.

Outputs are written into a temporary sibling folder that is moved into place when the
run completes. The requested folder may be absent, empty, or a previous output of this
toolkit (recognised by the marker file it writes); anything else is refused, because
replacing it would delete files the toolkit did not make.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

MARKER = ".cyclo_ocp_output"


class OutputDirError(Exception):
    """The requested output folder cannot be used (reported as exit 2)."""

    def __init__(self, path: Path, message: str):
        super().__init__(message)
        self.path, self.message = Path(path), message

    def line(self) -> str:
        return f"--out {self.path}: {self.message}"


def check_target(target: Path) -> None:
    """Raise :class:`OutputDirError` unless ``target`` may be (re)placed by a run's output."""
    target = Path(target)
    if target.exists() or target.is_symlink():
        if not target.is_dir():
            raise OutputDirError(target, "exists and is not a folder")
        entries = list(target.iterdir())
        if entries and not (target / MARKER).is_file():
            raise OutputDirError(target, "folder is not empty and holds no earlier cyclo_ocp output; "
                                         "choose another folder or empty it")
    parent = target.parent
    probe = parent
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise OutputDirError(target, f"{probe} is not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise OutputDirError(target, f"cannot write in {probe}")


class OutputDir:
    """Write outputs under ``self.tmp``; on success they replace ``target`` in one move.

    Use as a context manager: the folder is committed when the block finishes and thrown
    away when it raises.
    """

    def __init__(self, target: Path, command: str = ""):
        self.target = Path(target)
        check_target(self.target)
        try:
            self.target.parent.mkdir(parents=True, exist_ok=True)
            self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.", dir=self.target.parent))
        except OSError as exc:
            raise OutputDirError(self.target, exc.strerror or str(exc)) from None
        os.chmod(self.tmp, 0o755)  # mkdtemp makes it private; outputs are for people to read
        (self.tmp / MARKER).write_text(f"written by cyclo_ocp {command}\n")

    def path(self, name: str) -> Path:
        return self.tmp / name

    def commit(self) -> Path:
        old = None
        if self.target.exists():
            check_target(self.target)  # it may have changed while the run went on
            old = self.target.parent / f".{self.target.name}.old.{os.getpid()}"
            os.replace(self.target, old)
        os.replace(self.tmp, self.target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return self.target

    def discard(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)

    def __enter__(self) -> "OutputDir":
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            self.commit()
        else:
            self.discard()
        return False
