"""The project's controllers as policies of the RL environments (baselines for RL agents).

`AutopilotPolicy` closes the loop of the environment with the project's guidance, heading law
(PD, SMC, TSMC, STA-SOSMC), shared surge loop and thrust allocation, on the vehicle's measured state
(not the agent's observation), and returns the thrusts as an action in [-1, 1]. Its gains are the
shipped tuned gains (auv_mj/data/tuned_gains.toml) unless given. On the same seeds it meets the same
episodes (start, vehicle, current) as an agent, so returns compare directly.
"""

from __future__ import annotations

import numpy as np

from auv_mj.controllers import SurgeConfig, registry
from auv_mj.data.tuned import load_gains
from auv_mj.envs.task import PathTask, thrust_to_action
from auv_mj.guidance.laws import GuidanceConfig
from auv_mj.loop.autopilot import Autopilot

__all__ = ["AutopilotPolicy", "evaluate"]


class AutopilotPolicy:
    """The project's autopilot (`auv_mj.loop.autopilot.Autopilot`) acting in a path-following environment.

    Parameters
    ----------
    task : PathTask
        The environment's task (path, design speed and target gain, nominal vehicle, control period).
    controller : str
        Heading law name ("pd", "smc", "tsmc", "sta-sosmc").
    gains : dict, optional
        Gains of the law (default: the shipped tuned gains, completed with the law's defaults).
    allocation : {"yaw-priority", "clip"}
    """

    def __init__(self, task: PathTask, controller: str = "pd", gains: dict | None = None,
                 allocation: str = "yaw-priority"):
        registry.get_law(controller)          # a ConfigError naming the allowed laws if unknown
        if gains is None:
            gains = load_gains().get(controller, {})
        self.name, self.task = controller, task
        cfg = task.config
        self.autopilot = Autopilot(task.table, GuidanceConfig(speed=cfg.speed, k_s=cfg.target_gain), controller,
                                   [gains], [SurgeConfig()], allocation, task.nominal, cfg.control_period)
        self.last = None

    def reset(self) -> None:
        self.autopilot.reset()

    def __call__(self, state: np.ndarray) -> np.ndarray:
        """Action in [-1, 1]^2 for the measured state (x, y, psi, u, v, r)."""
        self.last = self.autopilot.command(np.asarray(state, dtype=float).reshape(1, 6))
        p = self.task.nominal
        return thrust_to_action(self.last.thrust[0], p.thrust_min, p.thrust_max)


def evaluate(env, policy, seeds) -> np.ndarray:
    """Return of one episode per seed of a `PathFollowingEnv` under `policy`.

    `policy` is an `AutopilotPolicy` (fed the vehicle's state) or any callable of the observation
    (e.g. a trained agent's ``lambda obs: model.predict(obs, deterministic=True)[0]``).
    """
    returns = []
    for seed in seeds:
        obs, _ = env.reset(seed=int(seed))
        if isinstance(policy, AutopilotPolicy):
            policy.reset()
        total, done = 0.0, False
        while not done:
            if isinstance(policy, AutopilotPolicy):
                action = policy(env.unwrapped.dm_env.physics.body_state())
            else:
                action = policy(obs)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += reward
            done = terminated or truncated
        returns.append(total)
    return np.array(returns)
