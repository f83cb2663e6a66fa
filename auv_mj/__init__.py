"""auv-mj: a MuJoCo-backed simulator and control laboratory for underactuated AUVs following planar paths.

The control laws live in the top-level package ``controllers`` shipped beside this one. A folder or
module named ``controllers`` earlier on ``sys.path`` (typically in the working directory of a notebook
or of ``python -m``) would hide it; importing auv_mj then fails at once with one line naming it.

Importing the package registers the Gymnasium environment ``auv_mj/PathFollowing-v0`` (lazily, without
importing Gymnasium: see `auv_mj._registration`).
"""

import sys as _sys


def _controllers_shadowed() -> str | None:
    """The one-line message if ``import controllers`` would not find auv-mj's own package, else None."""
    import importlib.util
    from pathlib import Path

    expected = Path(__file__).resolve().parent.parent / "controllers"
    module = _sys.modules.get("controllers")
    try:
        spec = module.__spec__ if module is not None else importlib.util.find_spec("controllers")
    except (ImportError, ValueError):
        spec = None
    if spec is None:
        return None   # not importable at all: the import itself reports it
    found = [Path(p) for p in (spec.submodule_search_locations or [])] or [Path(spec.origin or "?")]
    if any(p.resolve() == expected for p in found if p.exists()):
        return None
    where = found[0]
    kind = "folder" if where.is_dir() else "module"
    return (f"the {kind} {where} hides auv-mj's `controllers` package (its directory comes first on "
            f"sys.path); rename it or start Python in another directory")


def _check_controllers() -> None:
    message = _controllers_shadowed()
    if message is None:
        return
    # `python -m auv_mj.cli` (argv[0] is still "-m" while its package is imported) or the console script
    argv0 = (getattr(_sys, "argv", None) or [""])[0]
    if argv0 == "-m" or argv0.endswith(("auv-mj", "auv-mj.exe")):
        print(f"auv-mj: error: {message}", file=_sys.stderr)
        raise SystemExit(2)
    raise ImportError(message, name="controllers")


_check_controllers()

from auv_mj import _registration  # noqa: E402

_registration.install()
