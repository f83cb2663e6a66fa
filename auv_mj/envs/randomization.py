"""Per-episode domain randomisation for the RL environments: a true plant and a current per episode.

An RL policy trained on the nominal model only is brittle; the environments therefore draw, at
every reset, the vehicle the episode simulates from the robustness study's uncertainty model (every
coefficient drawn independently, uniform +-20 % by default). `Randomization.sample` is the one place
that draws; it is to delegate to the study's per-seed sampler in auv_mj.loop.disturbances once that
exists (the draws below are the same distribution):

uncertainty ``w``
    every inertia, added-mass and damping coefficient (m, I_z, X_udot, Y_vdot, N_rdot, X_u, X_uu,
    Y_v, Y_vv, N_r, N_rr) multiplied by an independent factor ``U(1 - w, 1 + w)``; thruster data
    unchanged. ``w = 0`` is the nominal vehicle.
current ``c``
    an inertial-frame current of uniformly random direction and magnitude ``U(0, c)`` [m/s],
    constant over the episode.

The episode's seeded `numpy.random.Generator` gives one integer seed per episode, from which `draw`
spawns its own streams, so the same seed gives the same vehicles in the dm_control task, the
Gymnasium environment and the vector environment. Thrust effectiveness is not drawn (the
environments apply the commanded thrust).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from auv_mj.config import check_range
from auv_mj.loop.disturbances import COEFFICIENTS, DisturbanceConfig, draw
from auv_mj.physics.vehicle import VehicleParams

__all__ = ["Randomization", "NOMINAL", "UNCERTAIN"]

#: the coefficients drawn per episode (VehicleParams field names)
UNCERTAIN = COEFFICIENTS


@dataclass(frozen=True)
class Randomization:
    """What varies from one episode to the next (see the module docstring).

    Attributes
    ----------
    uncertainty : float
        Half-width w of the uniform factor on each coefficient [-], in [0, 0.9].
    current : float
        Largest current speed [m/s], in [0, 2].
    """

    uncertainty: float = 0.2
    current: float = 0.0

    def __post_init__(self):
        check_range("randomization.uncertainty", self.uncertainty, 0.0, 0.9)
        check_range("randomization.current", self.current, 0.0, 2.0, unit="m/s")

    def sample(self, nominal: VehicleParams, rng: np.random.Generator) -> tuple[VehicleParams, np.ndarray]:
        """(true vehicle, inertial current (2,) [m/s]) of one episode."""
        config = DisturbanceConfig(uncertainty=self.uncertainty, uncertainty_distribution="uniform",
                                   current_max=self.current)
        d = draw(config, int(rng.integers(2**63)), nominal, 1.0)
        return d.true_params, d.current


#: no randomisation: every episode on the nominal vehicle in still water
NOMINAL = Randomization(uncertainty=0.0, current=0.0)
