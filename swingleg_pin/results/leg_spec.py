"""The leg a result was run on, as its file stores it: a built-in name, or a URDF path
relative to the result."""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

from swingleg_pin.errors import ResultFileError
from swingleg_pin.forces import SelfImpactParameters
from swingleg_pin.models.names import is_leg_name


def leg_spec(
    leg: str, options: dict[str, object], result_dir: str | os.PathLike[str]
) -> dict[str, object]:
    """The leg spec stored in a result: a built-in name, or a URDF path relative to it."""
    name = str(leg)
    if not is_leg_name(name):
        target = Path(name).resolve()
        with contextlib.suppress(ValueError):  # another drive: keep it absolute
            name = os.path.relpath(target, Path(result_dir).resolve())
        name = Path(name).as_posix() if not os.path.isabs(name) else str(target)
    return {"leg": name, "options": _scalar_options(options)}


def _scalar_options(options: dict[str, object]) -> dict[str, object]:
    """``options`` with a ``knee_stop=SelfImpactParameters`` written, in its place, as load_leg's
    scalar keys (``r`` and ``switch`` always, ``k``, ``c``, ``r_force`` where not Table 1's)."""
    out: dict[str, object] = {}
    for key, value in options.items():
        if not isinstance(value, SelfImpactParameters):
            out[key] = value
            continue
        table1 = SelfImpactParameters()
        out["r"], out["switch"] = value.sharpness, value.switch
        for name, x, default in (
            ("k", value.stiffness, table1.stiffness),
            ("c", value.damping, table1.damping),
            ("r_force", value.force_sharpness, table1.force_sharpness),
        ):
            if x != default:
                out[name] = x
    return out


_SPEC_VALUE = (str, int, float, bool, type(None))


def parse_leg_spec(text: str, result_path: Path) -> tuple[str, dict[str, object]]:
    """``(leg, options)`` of a stored spec; a URDF path resolved against the result's directory."""
    try:
        spec = json.loads(text)
    except ValueError:
        spec = None
    ok = (
        isinstance(spec, dict)
        and set(spec) <= {"leg", "options"}
        and isinstance(spec.get("leg"), str)
        and isinstance(spec.get("options", {}), dict)
        and all(
            isinstance(k, str) and isinstance(v, _SPEC_VALUE)
            for k, v in spec.get("options", {}).items()
        )
    )
    if not ok:
        raise ResultFileError(f"{result_path}: malformed leg spec {text[:80]!r}")
    name = spec["leg"]
    if not is_leg_name(name):
        name = str(result_path.parent / name)  # an absolute path stays as it is
    return name, dict(spec.get("options", {}))
