"""auv-mj: a MuJoCo-backed simulator and control laboratory for underactuated AUVs following planar paths.

The control laws live in the top-level package ``controllers`` shipped beside this one. A folder or
module named ``controllers`` earlier on ``sys.path`` (typically in the working directory of a notebook
or of ``python -m``) would hide it; importing auv_mj then fails at once with one line naming it.

Importing the package registers the Gymnasium environment ``auv_mj/PathFollowing-v0`` (lazily, without
importing Gymnasium: see `auv_mj._registration`).

Numba's on-disk cache is keyed by the source tree (`_numba_cache`): a cached kernel embeds the code
and layout constants it calls from *other* modules, and Numba only checks the stamp of the kernel's
own file, so after editing e.g. a layout one module away it would load a stale kernel.
"""

import os as _os
import sys as _sys


def _source_digest(*folders) -> str:
    """Digest of the path, size and modification time of every ``*.py`` file under `folders`."""
    import hashlib
    from pathlib import Path

    h = hashlib.sha256()
    for folder in map(Path, folders):
        for f in sorted(folder.rglob("*.py")):
            st = f.stat()
            h.update(f"{f.relative_to(folder.parent)}:{st.st_size}:{st.st_mtime_ns};".encode())
    return h.hexdigest()[:16]


def _numba_cache() -> None:
    """Point Numba's cache at ``~/.cache/auv-mj/numba/<digest of the auv_mj and controllers sources>``
    (the three most recent other trees are kept, older ones pruned), unless the user set
    ``NUMBA_CACHE_DIR``. Costs a stat of ~100 files."""
    if "NUMBA_CACHE_DIR" in _os.environ:
        return
    import shutil
    from pathlib import Path

    here = Path(__file__).resolve().parent
    base = Path(_os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "auv-mj" / "numba"
    target = base / _source_digest(here, here.parent / "controllers")
    try:
        target.mkdir(parents=True, exist_ok=True)
        others = sorted((d for d in base.iterdir() if d != target), key=lambda d: d.stat().st_mtime)
        for old in others[:-3]:
            shutil.rmtree(old, ignore_errors=True)
    except OSError:
        return   # unwritable home: Numba keeps its own default locations
    _os.environ["NUMBA_CACHE_DIR"] = str(target)
    if "numba" in _sys.modules:   # numba imported before auv_mj: its config was already read
        _sys.modules["numba"].config.CACHE_DIR = str(target)


_numba_cache()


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
