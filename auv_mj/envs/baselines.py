"""The project's controllers as policies of the RL environments (baselines for RL agents).

`AutopilotPolicy` closes the loop of the environment with the project's guidance, heading law
(PD, SMC, TSMC, STA-SOSMC), shared surge loop and thrust allocation, on the vehicle's measured state
(not the agent's observation), and returns the thrusts as an action in [-1, 1]. Its gains are the
shipped tuned gains (auv_mj/data/tuned_gains.toml) unless given. On the same seeds it meets the same
episodes (start, vehicle, current) as an agent, so returns compare directly.
"""

from __future__ import annotations

import numpy as np

import controllers
from auv_mj.envs.task import PathTask
from auv_mj.experiments.tuned import load_gains
from auv_mj.guidance.laws import Guidance, GuidanceConfig
from auv_mj.loop.allocation import allocate

__all__ = ["AutopilotPolicy", "evaluate"]


class AutopilotPolicy:
    """A controller of auv-mj acting in a path-following environment.

    Parameters
    ----------
    task : PathTask
        The environment's task (path, design speed, nominal vehicle, control period).
    controller : str
        Heading law name ("pd", "smc", "tsmc", "sta-sosmc").
    gains : dict, optional
        Gains of the law (default: shipped tuned gains, else the law's defaults).
    """

    def __init__(self, task: PathTask, controller: str = "pd", gains: dict | None = None):
        law = controllers.get_law(controller)
        if gains is None:
            gains = load_gains().get(controller, {})
        self.name = controller
        self.task = task
        p = task.nominal
        cfg = task.config
        self._guidance = Guidance(task.table, GuidanceConfig(speed=cfg.speed, k_s=cfg.target_gain), p, 1,
                                  cfg.control_period)
        self._ctrl = controllers.make_controller(controller, [law.validate_gains(gains)],
                                                 [controllers.SurgeConfig()], p, cfg.control_period)
        self.reset()

    def reset(self) -> None:
        self._guidance.reset()
        self._ctrl.reset()
        self._F_applied = np.zeros(1)

    def __call__(self, state: np.ndarray) -> np.ndarray:
        """Action in [-1, 1]^2 for the measured state (x, y, psi, u, v, r)."""
        p = self.task.nominal
        meas = np.asarray(state, dtype=float).reshape(1, 6)
        ref = self._guidance.update(meas, self._F_applied)
        F_u, N, _, _ = self._ctrl.command(ref, meas)
        thrust, self._F_applied, _, sat = allocate(F_u, N, p.lever_arm, p.thrust_min, p.thrust_max)
        self._ctrl.commit(sat)
        return 2.0 * (thrust[0] - p.thrust_min) / (p.thrust_max - p.thrust_min) - 1.0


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
