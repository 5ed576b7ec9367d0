"""Runs ``swingleg`` commands one after another under a memory limit (for the fuzz test).

``python tests/cli_worker.py LIMIT_BYTES`` reads one JSON list of arguments per
line on stdin and answers one JSON line ``{"code": ..., "stderr": ...}`` per
command. Anything that escapes ``main`` (it should be nothing) is reported as
``"code": "escaped ..."``. Imports happen once, so each command costs only its
own work.
"""

from __future__ import annotations

import contextlib
import io
import json
import resource
import sys
import traceback


def serve(limit: int) -> None:
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    from swingleg_pin.cli import main

    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        argv = json.loads(line)
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code: object = main(argv)
            except BaseException as exc:  # noqa: BLE001 - reporting it is the point
                code = f"escaped {type(exc).__name__}: {exc}"
                err.write(traceback.format_exc())
        print(json.dumps({"code": code, "stderr": err.getvalue()}), flush=True)


if __name__ == "__main__":
    serve(int(sys.argv[1]))
