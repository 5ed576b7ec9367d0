"""Follow one ``TrackingSetup`` through ``run_tracking`` and count where it is handed.

A call of a package function counts when one of its arguments (``self``,
``*args`` and ``**kwargs`` included) *is* the setup, or one of the setup's field
values (by identity: the very object, its leg name, gait, integrator options,
gait columns, ...; numbers, booleans and None are left out, they carry no
identity). The calls are listed in order with their file and import layer (the
layers of ``[tool.importlinter]`` in ``pyproject.toml``, top first). A *return
into a layer already left* is a call whose layer differs from the previous
counted call's and was visited before: the setup's data went back down (or up)
into a layer it had left.

    python scripts/trace_setup_path.py [--list]

Exit status 1 when the path exceeds issue 21's bounds (40 calls, 12 returns).
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import sys
from pathlib import Path

import swingleg_pin

PACKAGE = Path(swingleg_pin.__file__).resolve().parent

#: The layers, top first (the import contract's; names within a layer are siblings).
LAYERS = [
    {"cli"},
    {"sweep", "reports"},
    {"figures"},
    {"experiments", "walking", "optimal"},
    {"visualization"},
    {"results"},
    {"simulation"},
    {"control"},
    {"reference", "models"},
    {"leg"},
    {"forces", "conventions"},
    {"pools", "validation", "io"},
    {"errors", "limits", "checkpoints"},
]
MAX_CALLS, MAX_RETURNS = 40, 12


def layer_of(path: Path) -> int | None:
    """The index in :data:`LAYERS` of a package file (None outside the package)."""
    try:
        rel = path.resolve().relative_to(PACKAGE)
    except ValueError:
        return None
    top = rel.parts[0].removesuffix(".py")
    for i, names in enumerate(LAYERS):
        if top in names:
            return i
    return None


def trace(setup: object) -> list[tuple[str, str, int | None]]:
    """``(file, function, layer)`` of every call handed ``setup``, in call order."""
    from swingleg_pin.experiments.tracking import run_tracking

    calls: list[tuple[str, str, int | None]] = []
    values = [getattr(setup, f.name) for f in dataclasses.fields(setup)]  # type: ignore[arg-type]
    values.append(getattr(setup, "leg_name", None))
    carried = {id(setup)} | {
        id(v) for v in values if v is not None and not isinstance(v, bool | int | float)
    }

    def profile(frame, event, arg):  # type: ignore[no-untyped-def]
        if event != "call":
            return
        code = frame.f_code
        n_args = code.co_argcount + code.co_kwonlyargcount
        n_args += bool(code.co_flags & inspect.CO_VARARGS)
        n_args += bool(code.co_flags & inspect.CO_VARKEYWORDS)
        args = [frame.f_locals.get(n) for n in code.co_varnames[:n_args]]
        if code.co_flags & inspect.CO_VARARGS or code.co_flags & inspect.CO_VARKEYWORDS:
            args += [x for a in args if isinstance(a, tuple | dict) for x in (
                a.values() if isinstance(a, dict) else a)]  # fmt: skip
        path = Path(code.co_filename)
        layer = layer_of(path)
        if layer is not None and any(id(a) in carried for a in args):
            calls.append((str(path), code.co_name, layer))

    sys.setprofile(profile)
    try:
        run_tracking(setup)
    finally:
        sys.setprofile(None)
    return calls


def returns_into_left_layers(layers: list[int | None]) -> int:
    """Calls that enter a layer, other than the previous call's, visited before."""
    seen: set[int | None] = set()
    count, previous = 0, object()
    for layer in layers:
        if layer != previous and layer in seen:
            count += 1
        seen.add(layer)
        previous = layer
    return count


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--list", action="store_true", help="print every call")
    args = parser.parse_args()
    from swingleg_pin.experiments.tracking import TrackingSetup

    setup = TrackingSetup(case="A", strides=0.5)
    calls = trace(setup)
    if args.list:
        for path, name, layer in calls:
            rel = Path(path).resolve().relative_to(PACKAGE.parent)
            print(f"{layer!s:>4}  {rel}:{name}")
    files = {p for p, _, _ in calls}
    returns = returns_into_left_layers([layer for _, _, layer in calls])
    print(f"{len(calls)} calls in {len(files)} files, {returns} returns into a layer already left")
    return 0 if len(calls) <= MAX_CALLS and returns <= MAX_RETURNS else 1


if __name__ == "__main__":
    sys.exit(main())
