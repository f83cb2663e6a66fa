"""Heading controllers of auv-mj, one module each, behind `controllers.base.HeadingLaw`.

All share the guidance, the surge loop and the thrust allocation (controllers/base.py).
"""

from __future__ import annotations

from controllers.base import Controller, HeadingLaw, SurgeConfig, SurgeLoop
from controllers.pd import PD
from controllers.smc import SMC
from controllers.sta_sosmc import STASOSMC
from controllers.tsmc import TSMC

__all__ = ["CONTROLLERS", "get_law", "make_controller", "describe", "Controller", "SurgeConfig"]

CONTROLLERS: dict[str, type[HeadingLaw]] = {cls.name: cls for cls in (PD, SMC, TSMC, STASOSMC)}


def get_law(name: str) -> type[HeadingLaw]:
    from auv_mj.errors import ConfigError

    try:
        return CONTROLLERS[name]
    except KeyError:
        raise ConfigError(f"unknown controller '{name}' (one of: {', '.join(CONTROLLERS)})",
                          key="controller.name") from None


def make_controller(name: str, gains: list[dict], surge: list[SurgeConfig], nominal, period: float) -> Controller:
    """A batched controller of `len(gains)` runs: one gain dict and surge config per run."""
    law_cls = get_law(name)
    n = len(gains)
    arrays = {k: [g[k] for g in gains] for k in law_cls.defaults()}
    law = law_cls(arrays, nominal, n, period)
    return Controller(law, SurgeLoop(list(surge), nominal, n, period))


def describe() -> dict[str, str]:
    return {name: f"{cls.title}: gains {', '.join(cls.GAINS)}" for name, cls in CONTROLLERS.items()}
