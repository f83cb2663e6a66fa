"""What a study command uses, said on its first output line, and the warning for seeds that draw nothing.

``compare`` and ``tune`` print `setup_line` first (plant, disturbance preset(s), gains) and warn
(`warn_if_seeds_draw_nothing`) when ``--seeds N > 1`` is asked under a configuration in which the
seed changes nothing: every seed would be the same run, the spread over seeds zero and every
paired test untestable or tied for no reason (docs/model.md §5.5).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

__all__ = ["draws_nothing", "setup_line", "warn_if_seeds_draw_nothing", "gains_description"]


def draws_nothing(scenario) -> bool:
    """True when the scenario's seed changes nothing in the run: no uncertainty draw, no random
    force, no random current, no fault, no sensor noise, no random path (and no navigation
    filter's own noise: the filter only sees what the sensors give)."""
    d = scenario.disturbance
    drawn = ((d.uncertainty > 0 and d.uncertainty_distribution != "fixed") or d.random_amplitude > 0
             or d.current_max > 0 or d.current_sigma > 0 or d.fault_fraction > 0
             or any(float(v) > 0 for v in d.noise.sigmas))
    path = scenario.path
    random_path = isinstance(path, dict) and path.get("type") == "random" and "seed" not in path
    return not (drawn or random_path)


def gains_description(option: str | None) -> str:
    """How ``--gains`` reads in the setup line."""
    from pathlib import Path

    from auv_mj.config import read_toml
    from auv_mj.data import tuned

    if not option:
        return "each scenario's own"
    if option == "defaults":
        return "the controllers' hand-tuned defaults"
    path = tuned.named_gains_file(option)
    try:
        status = read_toml(path).get("status", "from file")
    except Exception:
        status = "from file"
    return f"{status} ({Path(path).name})"


def setup_line(command: str, plant: str, scenarios: Sequence, gains: str, extra: str = "") -> str:
    """``auv-mj COMMAND: plant P, preset(s) ..., gains G[, extra]``."""
    presets = list(dict.fromkeys(s.disturbance.preset for s in scenarios))
    nav = list(dict.fromkeys(getattr(getattr(s, "navigation", None), "filter", None) for s in scenarios))
    nav = [n for n in nav if n]
    text = (f"auv-mj {command}: plant {plant}, disturbance preset {', '.join(presets) or '-'}, gains {gains}"
            + (f", navigation filter {', '.join(nav)}" if nav else ""))
    return text + (f"; {extra}" if extra else "")


def warn_if_seeds_draw_nothing(scenarios: Sequence, seeds: int, option: str = "--seeds") -> None:
    """A `ConfigWarning` when `seeds` > 1 but no scenario draws anything from its seed."""
    from auv_mj.errors import ConfigWarning

    if seeds > 1 and all(draws_nothing(s) for s in scenarios):
        presets = ", ".join(dict.fromkeys(s.disturbance.preset for s in scenarios))
        warnings.warn(f"{option} {seeds}: preset {presets} draws nothing from the seed, so the {seeds} seeds are "
                      f"{seeds} identical runs (zero spread, no paired test); use --set disturbance.preset=robust "
                      f"(or paper) for seeds that differ", ConfigWarning, stacklevel=2)
