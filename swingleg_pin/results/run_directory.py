"""Run directories: one manifest per ``--out DIR``, so a directory says whether its run is complete.

A command that writes a run into ``--out DIR`` holds it open as a
:class:`RunDirectory`: on entry it removes the files that its manifest
(``DIR/swingleg-manifest.json``) lists from an earlier run, and only those, and
marks the directory incomplete; on a clean exit it records every file the run
wrote and marks it complete, last of all. A directory therefore either holds a
complete run (``"complete": true``) or says that it does not. Files the
package did not write are never removed; a non-empty directory without a
manifest is refused rather than mixed with.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
import time
from pathlib import Path

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.writing import write_json

#: Name of the manifest a run directory keeps.
MANIFEST = "swingleg-manifest.json"


class RunDirectory:
    """An output directory holding one run, with its manifest (see the module doc).

    Use as ``with RunDirectory(out, "track") as run_dir: ...``. Outputs are
    written under ``run_dir.path`` with the atomic writers of :mod:`swingleg_pin.writing`.
    """

    def __init__(self, path: str | os.PathLike[str], command: str) -> None:
        if str(path).strip() == "":
            raise InvalidParameterError("--out must name a directory, got an empty string")
        self.path = Path(path)
        self.command = command
        if self.path.exists() and not self.path.is_dir():
            raise InvalidParameterError(f"--out {self.path} exists and is not a directory")
        self._started = 0.0

    @property
    def manifest(self) -> Path:
        return self.path / MANIFEST

    def _previous_files(self) -> list[Path]:
        if not self.manifest.exists():
            if self.path.exists() and any(self.path.iterdir()):
                raise InvalidParameterError(
                    f"--out {self.path} holds files that swingleg did not write (no {MANIFEST}); "
                    "choose a new or empty directory"
                )
            return []
        try:
            doc = json.loads(self.manifest.read_text())
            names = doc["files"]
            if not (isinstance(names, list) and all(isinstance(n, str) for n in names)):
                raise TypeError
        except (OSError, ValueError, KeyError, TypeError):
            raise InvalidParameterError(
                f"{self.manifest} is not a swingleg manifest; remove it or choose another --out"
            ) from None
        root = self.path.resolve()
        files = []
        for name in names:
            p = (self.path / name).resolve()
            if p.parent != root and root not in p.parents:
                continue  # a manifest never reaches outside its directory
            files.append(p)
        return files

    def _write_manifest(self, files: list[str], complete: bool) -> None:
        doc = {
            "command": self.command,
            "complete": complete,
            "started": time.strftime("%Y-%m-%dT%H:%M:%S", time.localtime(self._started)),
            "files": sorted(files),
        }
        write_json(self.manifest, doc)

    def _written(self) -> list[str]:
        """Files under the directory modified since the run started (atomic writes: all ours)."""
        out = []
        for p in self.path.rglob("*"):
            if p.is_file() and p.name != MANIFEST and p.stat().st_mtime >= self._started - 1e-3:
                out.append(p.relative_to(self.path).as_posix())
        return out

    def _check_writable(self) -> None:
        """Refuse a directory the run cannot write in, naming it (not a temporary file)."""
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            fd, probe = tempfile.mkstemp(prefix=".swingleg-write-probe.", dir=self.path)
            os.close(fd)
            os.unlink(probe)
        except OSError as exc:
            raise InvalidParameterError(
                f"--out {self.path}: cannot write there ({exc.strerror or exc})"
            ) from None

    def __enter__(self) -> RunDirectory:
        previous = self._previous_files()
        self._check_writable()
        self._started = time.time()
        for p in previous:
            with contextlib.suppress(FileNotFoundError):
                if p.is_file():
                    p.unlink()
        _remove_empty_dirs(self.path)
        self._write_manifest([], complete=False)
        return self

    def __exit__(self, exc_type: type | None, *exc: object) -> None:
        self._write_manifest(self._written(), complete=exc_type is None)


def _remove_empty_dirs(root: Path) -> None:
    for d in sorted((p for p in root.rglob("*") if p.is_dir()), key=lambda p: -len(p.parts)):
        with contextlib.suppress(OSError):
            d.rmdir()  # only succeeds if empty
