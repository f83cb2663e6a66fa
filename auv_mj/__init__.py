"""auv-mj: a MuJoCo-backed simulator and control laboratory for underactuated AUVs following planar paths.

The control laws are the subpackage ``auv_mj.controllers``, whose sources are the top-level
``controllers/`` folder of the repository (mapped by ``pyproject.toml``, as ``mjcf/`` is mapped to
``auv_mj.mjcf``): a wheel holds it as ``site-packages/auv_mj/controllers``, an editable install maps
the name to the source folder.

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


#: cached kernel trees kept besides the current one: several checkouts or virtual environments of
#: auv-mj on one machine each have their own tree, and pruning one that is still in use would make
#: its next command recompile everything (minutes)
KEEP_TREES = 12


def _numba_cache() -> None:
    """Point Numba's cache at ``~/.cache/auv-mj/numba/<digest of the auv_mj and controllers sources>``
    (the `KEEP_TREES` most recent other trees are kept, older ones pruned), unless the user set
    ``NUMBA_CACHE_DIR``. Costs a stat of ~100 files."""
    if "NUMBA_CACHE_DIR" in _os.environ:
        return
    import shutil
    from pathlib import Path

    here = Path(__file__).resolve().parent
    base = Path(_os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "auv-mj" / "numba"
    # the controllers' sources: inside the package in a wheel, beside it in a checkout (editable install)
    controllers = here / "controllers" if (here / "controllers").is_dir() else here.parent / "controllers"
    target = base / _source_digest(here, controllers)
    try:
        target.mkdir(parents=True, exist_ok=True)
        others = sorted((d for d in base.iterdir() if d != target), key=lambda d: d.stat().st_mtime)
        for old in others[:-KEEP_TREES]:
            shutil.rmtree(old, ignore_errors=True)
    except OSError:
        return   # unwritable home: Numba keeps its own default locations
    _os.environ["NUMBA_CACHE_DIR"] = str(target)
    if "numba" in _sys.modules:   # numba imported before auv_mj: its config was already read
        _sys.modules["numba"].config.CACHE_DIR = str(target)


_numba_cache()


from auv_mj import _registration  # noqa: E402  (after the cache is set)

_registration.install()
