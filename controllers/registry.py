"""The registry of heading laws: one place that lists them and dispatches to their kernels.

Built-in laws have fixed integer ids (their position in `BUILTIN`); the compiled autopilot
(`auv_mj.loop.autopilot`) calls `law_output(law_id, ...)`, which branches on that id, so one
cached compiled loop serves every built-in law (no specialisation per law, no recompilation).
Adding a fifth built-in controller means: its module (a `HeadingLaw` subclass and its kernel),
and here an import, an entry in `BUILTIN` and a branch in `law_output`.

A law defined elsewhere (a user's module, a test) is added at run time with `register`; it gets
an id past the built-ins, and the autopilot compiles (once per process, not cached on disk) a copy
of its kernels that calls that law's kernel directly (`dispatch_for`).
"""

from __future__ import annotations

from auv_mj.controllers.base import HeadingLaw
from auv_mj.controllers.pd import PD, pd_kernel
from auv_mj.controllers.smc import SMC, smc_kernel
from auv_mj.controllers.sta_sosmc import STASOSMC, sta_kernel
from auv_mj.controllers.tsmc import TSMC, tsmc_kernel
from numba import njit

from auv_mj.errors import ConfigError

__all__ = ["BUILTIN", "CONTROLLERS", "register", "unregister", "get_law", "law_id", "law_output", "dispatch_for",
           "describe"]

#: built-in laws; the position is the id `law_output` branches on
BUILTIN: tuple[type[HeadingLaw], ...] = (PD, SMC, TSMC, STASOSMC)
PD_ID, SMC_ID, TSMC_ID, STA_ID = range(len(BUILTIN))

#: every registered law by name (built-ins first)
CONTROLLERS: dict[str, type[HeadingLaw]] = {}
_IDS: dict[str, int] = {}
_DISPATCH: dict[str, object] = {}


@njit(cache=True)
def law_output(law, inp, g, st, rate):
    """(N, sigma) of built-in law `law` (its id) for one run; see `controllers.base`."""
    if law == PD_ID:
        return pd_kernel(inp, g, st, rate)
    if law == SMC_ID:
        return smc_kernel(inp, g, st, rate)
    if law == TSMC_ID:
        return tsmc_kernel(inp, g, st, rate)
    return sta_kernel(inp, g, st, rate)


def register(cls: type[HeadingLaw]) -> type[HeadingLaw]:
    """Add a heading law (usable as a class decorator). Its name must be new; its kernel a Numba
    function ``kernel(inp, g, st, rate) -> (N, sigma)``."""
    for attr in ("name", "title", "kernel"):
        if getattr(cls, attr, None) is None:
            raise TypeError(f"{cls.__name__} must define {attr}")
    if cls.name in CONTROLLERS and CONTROLLERS[cls.name] is not cls:
        raise ValueError(f"a controller named {cls.name!r} is already registered")
    CONTROLLERS[cls.name] = cls
    _IDS[cls.name] = len(_IDS) if cls.name not in _IDS else _IDS[cls.name]
    return cls


def unregister(name: str) -> None:
    """Remove a law added with `register` (built-ins stay)."""
    if any(b.name == name for b in BUILTIN):
        raise ValueError(f"{name!r} is built in")
    CONTROLLERS.pop(name, None)
    _IDS.pop(name, None)
    _DISPATCH.pop(name, None)


def get_law(name: str) -> type[HeadingLaw]:
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise ConfigError(f"unknown controller '{name}' (one of: {', '.join(CONTROLLERS)})",
                          key="controller.name") from None


def law_id(name: str) -> int:
    return _IDS[get_law(name).name]


def is_builtin(name: str) -> bool:
    return law_id(name) < len(BUILTIN)


def dispatch_for(name: str):
    """The `law_output` to compile the autopilot with for law `name`: the cached built-in dispatch,
    or, for a law registered at run time, a function calling its kernel."""
    if is_builtin(name):
        return law_output
    if name not in _DISPATCH:
        kernel = get_law(name).kernel

        @njit
        def custom_output(law, inp, g, st, rate):
            return kernel(inp, g, st, rate)

        _DISPATCH[name] = custom_output
    return _DISPATCH[name]


def describe() -> dict[str, str]:
    return {name: f"{cls.title}: gains {', '.join(cls.GAINS)}" for name, cls in CONTROLLERS.items()}


for _cls in BUILTIN:
    register(_cls)
