"""Register the Gymnasium environments (``auv_mj/PathFollowing-v0``) without importing Gymnasium.

``import auv_mj`` must stay cheap (the CLI starts with it), while
``gymnasium.make("auv_mj/PathFollowing-v0")`` must work after it. Importing Gymnasium to call its
``register`` would cost ~50-120 ms on every start, so registration is deferred: if Gymnasium is
already imported it happens at once, otherwise a one-shot import hook performs it right after
Gymnasium's own module has been executed. Both entry points are strings, so even then nothing of
dm_control or MuJoCo is imported before an environment is made.
"""

from __future__ import annotations

import importlib.machinery
import sys

ENV_ID = "auv_mj/PathFollowing-v0"
ENTRY_POINT = "auv_mj.envs.gymnasium_env:PathFollowingEnv"
VECTOR_ENTRY_POINT = "auv_mj.envs.vector:PathFollowingVectorEnv"


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent)."""
    from gymnasium.envs.registration import register, registry

    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point=ENTRY_POINT, vector_entry_point=VECTOR_ENTRY_POINT)


class _AfterGymnasiumImport:  # a meta path finder (importlib.abc costs ~20 ms to import)
    """Finds nothing itself; when ``gymnasium`` is first imported it lets the regular finders locate
    it and wraps the loader's ``exec_module`` so that `register_envs` runs once the module is ready."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)                       # one shot
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        exec_module = spec.loader.exec_module

        def exec_and_register(module):
            exec_module(module)
            register_envs()

        spec.loader.exec_module = exec_and_register      # this spec's own loader instance only
        return spec


def install() -> None:
    """Register now if Gymnasium is loaded, else when it is (called by ``import auv_mj``)."""
    if "gymnasium" in sys.modules:
        register_envs()
    elif not any(isinstance(f, _AfterGymnasiumImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterGymnasiumImport())
