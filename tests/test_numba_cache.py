"""Numba's cache is keyed by the whole source tree (auv_mj/__init__.py `_numba_cache`).

Numba checks only the stamp of a kernel's own file, while a cached kernel embeds the code and layout
constants it calls from other modules; so the cache folder must change whenever any source changes.
"""

import os
import subprocess
import sys

import auv_mj


def _tree(tmp_path):
    (tmp_path / "pkg" / "sub").mkdir(parents=True)
    (tmp_path / "pkg" / "a.py").write_text("A = 1\n")
    (tmp_path / "pkg" / "sub" / "b.py").write_text("B = (1, 2)\n")
    return tmp_path / "pkg"


def test_digest_changes_with_any_source_file_and_only_then(tmp_path):
    pkg = _tree(tmp_path)
    d0 = auv_mj._source_digest(pkg)
    assert auv_mj._source_digest(pkg) == d0
    (pkg / "notes.txt").write_text("not source")
    assert auv_mj._source_digest(pkg) == d0
    b = pkg / "sub" / "b.py"
    b.write_text("B = (1, 2, 3)\n")       # a layout one module away grows a field
    d1 = auv_mj._source_digest(pkg)
    assert d1 != d0
    st = b.stat()
    os.utime(b, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))   # same size, newer file
    assert auv_mj._source_digest(pkg) not in (d0, d1)


def test_import_sets_the_cache_folder_unless_the_user_did(tmp_path):
    code = "import auv_mj, os, numba; print(os.environ['NUMBA_CACHE_DIR']); print(numba.config.CACHE_DIR)"
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    folder, config = out.stdout.split()
    assert folder == config and folder.startswith(str(tmp_path / "auv-mj" / "numba"))
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == [str(tmp_path / "mine")] * 2
