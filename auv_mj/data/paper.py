"""The paper's published Tables 1-2 (``auv_mj/data/paper_tables.toml``) and which scenarios each covers.

Data below the experiments: reproduce compares against it, the figures annotate with it.
"""

from __future__ import annotations

from pathlib import Path

from auv_mj.config import read_toml

__all__ = ["PAPER_TABLES_FILE", "TABLES", "load_paper_tables"]

PAPER_TABLES_FILE = Path(__file__).parent / "paper_tables.toml"
TABLES = {"table1": ("paper-ellipse", "sinusoid"), "table2": ("bulb-turn",)}


def load_paper_tables() -> dict:
    return read_toml(PAPER_TABLES_FILE)
