"""Install the native hydrodynamics callback (``auv_mj/physics/_hydro.c``) as MuJoCo's ``mjcb_passive``.

``mjcb_passive`` is global to the process. The callback only acts on models whose first custom
numeric field carries its magic number and enable flag (``auv_mj.physics.model``), so other models
simulated in the same process are untouched. It is a C function, so it also runs inside
``mujoco.batch.Batch`` and ``mujoco.rollout`` thread pools (a Python callback cannot).
"""

from __future__ import annotations

import ctypes

import mujoco

__all__ = ["install", "uninstall", "installed"]

_CALLBACK_TYPE = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
_callback = None  # keeps the ctypes function object alive while MuJoCo holds its address


def _load():
    try:
        from auv_mj.physics import _hydro  # pyright: ignore[reportAttributeAccessIssue]
    except ImportError as exc:  # pragma: no cover - only without a compiled build
        raise ImportError(
            "auv_mj.physics._hydro (the native hydrodynamics callback) is not built: install auv-mj with "
            "`pip install .` or `pip install -e .` on a machine with a C compiler"
        ) from exc
    from auv_mj.physics.model import HYDRO_MAGIC

    if _hydro.MAGIC != HYDRO_MAGIC:
        raise ImportError("auv_mj.physics._hydro is stale (magic number differs): rebuild with `pip install -e .`")
    return _CALLBACK_TYPE(_hydro.passive_address)


def install() -> None:
    """Set the callback (idempotent)."""
    global _callback
    if _callback is None:
        _callback = _load()
    mujoco.set_mjcb_passive(_callback)


def uninstall() -> None:
    """Clear ``mjcb_passive`` (e.g. to time bare ``mj_step``)."""
    mujoco.set_mjcb_passive(None)


def installed() -> bool:
    return mujoco.get_mjcb_passive() is not None
