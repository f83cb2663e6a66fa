"""Shipped controller gains (``auv_mj/data/tuned_gains.toml``) and gain files written by ``tune``.

A gains file maps controller names to gain tables::

    status = "ssa"                      # how the gains were obtained
    command = "auv-mj tune ..."         # the exact command(s) that produced them
    [sta-sosmc]
    K = 3.1
    Lambda = 0.74

``best.toml`` files written by ``auv-mj tune`` hold a ``[controller]`` table instead (name and
gains, as in a scenario file); both forms are read by `load_gains`.

Two gains files are shipped: ``tuned_gains.toml`` (``--gains tuned``: tuned on the paper's nominal
set) and ``robust_gains.toml`` (``--gains robust``: every controller tuned with the same budget
for the expected cost under the ``robust`` preset, docs/model.md §4.4, with a ``[provenance]``
table: command, training scenarios and seeds, budget, best cost per controller, version).
"""

from __future__ import annotations

from pathlib import Path

import auv_mj.controllers as controllers
from auv_mj.config import read_toml
from auv_mj.errors import ConfigError

__all__ = ["TUNED_GAINS_FILE", "ROBUST_GAINS_FILE", "NAMED", "named_gains_file", "load_gains", "gain_overrides"]

TUNED_GAINS_FILE = Path(__file__).parent / "tuned_gains.toml"
ROBUST_GAINS_FILE = Path(__file__).parent / "robust_gains.toml"
#: ``--gains NAME`` shortcuts for the shipped files
NAMED = {"tuned": TUNED_GAINS_FILE, "robust": ROBUST_GAINS_FILE}
#: top-level keys of a gains file that are not controllers
META_KEYS = ("status", "command", "notes", "provenance", "preset")


def named_gains_file(option: str | Path | None) -> Path:
    """The file of ``--gains``: a shipped name (`NAMED`), a path, or None = the paper-tuned gains."""
    if option is None:
        return TUNED_GAINS_FILE
    return NAMED.get(str(option), Path(option))


def load_gains(path: str | Path | None = None) -> dict[str, dict[str, float]]:
    """Controller name -> gains, from a gains file (default: the shipped one) or a ``best.toml``.

    ``"defaults"`` means every controller's documented default (hand-tuned) gains.
    """
    if str(path) == "defaults":
        return {name: law.defaults() for name, law in controllers.CONTROLLERS.items()}
    path = named_gains_file(path)
    data = read_toml(path)
    if "controller" in data:  # a best.toml
        ctrl = data["controller"]
        if not isinstance(ctrl, dict) or not isinstance(ctrl.get("name"), str):
            raise ConfigError("[controller] needs a name", source=str(path), key="controller")
        if not isinstance(ctrl.get("gains", {}), dict):
            raise ConfigError("expected a table of gains", source=str(path), key="controller.gains")
        data = {ctrl["name"]: dict(ctrl.get("gains", {}))}
        key = "controller.name"
    else:
        key = None
    out = {}
    for name, table in data.items():
        if name in META_KEYS:
            continue
        if not isinstance(table, dict):
            raise ConfigError("expected a table of gains", source=str(path), key=name)
        try:
            law = controllers.get_law(name)
        except ConfigError as exc:
            raise ConfigError(exc.reason, source=str(path), key=key or name) from None
        try:
            law.validate_gains(table, prefix="controller.gains" if key else name)
        except ConfigError as exc:
            raise ConfigError(exc.reason, source=str(path), key=exc.key) from None
        out[name] = {k: float(v) for k, v in table.items()}
    return out


def gain_overrides(controller: str, gains: dict[str, dict[str, float]]) -> list[str]:
    """``--set`` strings that apply `gains[controller]` (none if the file has no entry for it)."""
    return [f"controller.gains.{k}={v!r}" for k, v in gains.get(controller, {}).items()]
