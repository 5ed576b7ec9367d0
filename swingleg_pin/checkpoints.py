"""Named points of a command where a test can hold it: interruption tests without sleeps.

A test that interrupts a command (Ctrl-C during a run, or while the viewer starts)
must interrupt it at a known point, not "after 0.3 s", which a loaded machine
turns into any point at all. The code calls :func:`checkpoint` at the points
that matter; normally that is one dictionary look-up. When the environment
names a point, the process stops there and waits:

- ``SWINGLEG_HOLD_AT=NAME`` (or ``NAME#K``: its K-th passage, default the first)
  names the point; ``SWINGLEG_HOLD_DIR=DIR`` is where the process, on reaching
  it, writes ``DIR/held`` (the point's name) and then waits until ``DIR/release``
  exists (at most 60 s).
- The test waits for ``held``, sends its signal, then writes ``release``. A
  signal whose handler raises (``KeyboardInterrupt``) ends the wait at once,
  exactly as a Ctrl-C at that point would; a handler that only records the
  signal (the viewer's) lets the wait end when ``release`` appears, and the
  command then sees the signal it recorded.

The points: ``written`` (a file was written by :func:`~swingleg_pin.writing.atomic_write`;
the first is a run directory's manifest), ``viewer-start`` (the viewer command,
before its server starts), ``viewer-server-started`` (the server process runs,
not yet connected), ``viewer-drawn`` (the leg is drawn, not yet serving),
``chunk-written`` (a sweep wrote a chunk of results).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

#: The environment variables a test sets (see the module doc).
HOLD_AT, HOLD_DIR = "SWINGLEG_HOLD_AT", "SWINGLEG_HOLD_DIR"
#: Longest hold (s): a test that never releases does not leave the process behind.
MAX_HOLD_S = 60.0

_passages: dict[str, int] = {}  # per process: how often each named point was reached


def checkpoint(name: str) -> None:
    """Mark the point ``name``; hold here if the environment asks for it (see the module doc)."""
    spec = os.environ.get(HOLD_AT)
    if not spec:
        return
    target, _, nth = spec.partition("#")
    if target != name:
        return
    _passages[name] = _passages.get(name, 0) + 1
    if _passages[name] != (int(nth) if nth.isdigit() else 1):
        return
    folder = Path(os.environ.get(HOLD_DIR, "."))
    (folder / "held").write_text(name)
    deadline = time.monotonic() + MAX_HOLD_S
    while not (folder / "release").exists() and time.monotonic() < deadline:
        time.sleep(0.01)
