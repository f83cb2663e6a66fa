"""Heading controllers of auv-mj (installed as ``auv_mj.controllers``), one module each, behind
`auv_mj.controllers.base.HeadingLaw`.

All share the guidance, the surge loop and the thrust allocation (the autopilot,
`auv_mj.loop.autopilot`). The laws are listed in `auv_mj.controllers.registry` (`BUILTIN_LAWS`:
one line per built-in law); a law defined elsewhere is added with `register`.
"""

from __future__ import annotations

from auv_mj.controllers.base import Gain, HeadingLaw, SurgeConfig
from auv_mj.controllers.registry import BUILTIN_NAMES, CONTROLLERS, describe, get_law, register, unregister

__all__ = ["BUILTIN_NAMES", "CONTROLLERS", "get_law", "register", "unregister", "describe", "Gain", "HeadingLaw",
           "SurgeConfig"]
