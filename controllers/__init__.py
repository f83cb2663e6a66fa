"""Heading controllers of auv-mj, one module each, behind `controllers.base.HeadingLaw`.

All share the guidance, the surge loop and the thrust allocation (the autopilot,
`auv_mj.loop.autopilot`). The laws are listed in `controllers.registry`.
"""

from __future__ import annotations

from auv_mj.controllers.base import HeadingLaw, SurgeConfig
from auv_mj.controllers.pd import PD
from auv_mj.controllers.registry import CONTROLLERS, describe, get_law, register
from auv_mj.controllers.smc import SMC
from auv_mj.controllers.sta_sosmc import STASOSMC
from auv_mj.controllers.tsmc import TSMC

__all__ = ["CONTROLLERS", "get_law", "register", "describe", "HeadingLaw", "SurgeConfig", "PD", "SMC", "TSMC",
           "STASOSMC"]
