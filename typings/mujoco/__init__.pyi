# MuJoCo's Python bindings are compiled modules without type stubs: every name is typed Any
# (pyright only; nothing imports this file at run time).
from typing import Any

def __getattr__(name: str) -> Any: ...
