"""Record meshcat commands without a server, and write them as a self-contained HTML file.

:class:`RecordingWindow` stands in for meshcat's ``ViewerWindow``: a
``meshcat.Visualizer(window=RecordingWindow())`` (and Pinocchio's
``MeshcatVisualizer`` on top of it) then records every command instead of
sending it. :func:`static_html` packs the recorded scene, animation included,
with meshcat's viewer script into one HTML page that needs no server and no
network (the same format as meshcat's own ``static_html``).
"""

from __future__ import annotations

import base64
from pathlib import Path
from typing import Any

import meshcat
import umsgpack


class RecordingWindow:
    """A meshcat window that keeps the packed commands, in order."""

    def __init__(self) -> None:
        self.commands: list[bytes] = []
        self.web_url = None

    def send(self, command: Any) -> None:
        """Keep a meshcat command (an object with ``lower()``, meshcat's packing form)."""
        self.commands.append(umsgpack.packb(command.lower()))

    def close(self) -> None:
        """Nothing to close (meshcat's interface)."""


def viewer_script() -> str:
    """meshcat's bundled viewer (``main.min.js``), read from the installed package."""
    path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    return path.read_text()


def static_html(commands: list[bytes], title: str = "swingleg-pin") -> str:
    """One HTML page replaying ``commands`` in meshcat's viewer, no server needed."""
    calls = "\n".join(
        "await viewer.handle_command_bytearray(Uint8Array.from(atob("
        f'"{base64.b64encode(c).decode("ascii")}"), ch => ch.charCodeAt(0)));'
        for c in commands
    )
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{viewer_script()}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(async () => {{
{calls}
}})();
</script>
</body>
</html>
"""
