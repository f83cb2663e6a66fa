"""Tests that would catch a wrong plant: both plants against each other, against SciPy's solve_ivp,
and against closed-form physics of the 3-DOF model."""

import mujoco
import numpy as np
import pytest

from auv_mj.physics import dynamics, hydro, plants
from auv_mj.physics import model as mjmodel
from auv_mj.physics.vehicle import load_vehicle

P = load_vehicle()
TURN = np.array([[120.0, 60.0]])  # N = b (T_stbd - T_port) = -18 N m: a turn to starboard


def _track(plant, duration=60.0, hold=1.0, cmd=TURN, current=None, tau_e=None, state=None):
    """Positions every `hold` seconds with `cmd` held."""
    plant.reset(state)
    if current is not None:
        plant.set_current(current)
    if tau_e is not None:
        plant.set_disturbance(tau_e)
    nstep = int(round(hold / plant.dt))
    out = [plant.state[0]]
    for _ in range(int(round(duration / hold))):
        plant.step(cmd, nstep=nstep)
        out.append(plant.state[0])
    return np.array(out)


@pytest.fixture(scope="module")
def reference():
    """The 60 s turning circle integrated by DOP853 at rtol = atol = 1e-11."""
    return _track(plants.AnalyticPlant(P, dt=1.0, method="solve_ivp"))


def test_turning_circle_cross_check_production_settings(reference):
    """MuJoCo plant (RK4, dt = 0.01 s, the production settings) vs solve_ivp: <= 1e-4 m."""
    mj = _track(plants.MujocoPlant(P, dt=0.01))
    dev = np.abs(mj[:, :2] - reference[:, :2]).max()
    assert dev <= 1e-4, dev
    assert np.ptp(reference[:, 0]) > 3.0  # it really turned (a circle several metres across)
    assert abs(reference[-1, 2]) > 2 * np.pi
    # and the analytic RK4 plant agrees as well
    an = _track(plants.AnalyticPlant(P, dt=0.01))
    assert np.abs(an[:, :2] - reference[:, :2]).max() <= 1e-4


def test_first_order_integrators_converge_at_first_order(reference):
    """Euler/implicitfast: the error halves when dt halves and is <= 0.2 m at dt = 0.01 s."""
    for integrator in ("euler", "implicitfast"):
        e1, e2 = (np.abs(_track(plants.MujocoPlant(P, dt=dt, integrator=integrator))[:, :2]
                         - reference[:, :2]).max() for dt in (0.01, 0.005))
        assert e1 <= 0.2
        assert e2 / e1 == pytest.approx(0.5, abs=0.05)


def test_cross_check_with_current_disturbance_and_lag():
    """Current, body-frame disturbance and the thruster lag, on the heavy hull: plants agree."""
    heavy = load_vehicle("heavy-hull")
    cmd = np.array([[900.0, 400.0]])
    kw = dict(duration=40.0, cmd=cmd, current=[0.3, -0.2], tau_e=[50.0, 120.0, -30.0])
    ref = _track(plants.AnalyticPlant(heavy, dt=1.0, method="solve_ivp"), **kw)
    mj = _track(plants.MujocoPlant(heavy, dt=0.01), **kw)
    assert np.abs(mj[:, :2] - ref[:, :2]).max() <= 1e-6


@pytest.mark.parametrize("kind", plants.PLANTS)
def test_pure_sway_force_accelerates_with_m22_not_m(kind):
    """From rest, a sway force F gives dv/dt = F/m22 (added mass), not F/m."""
    F, h = 100.0, 1e-6
    plant = plants.make_plant(kind, P, dt=h)
    plant.reset()
    plant.set_disturbance([0.0, F, 0.0])
    plant.step(np.zeros((1, 2)))
    accel = plant.state[0, 4] / h
    assert accel == pytest.approx(F / P.m22, rel=1e-6)
    assert abs(accel - F / P.mass) > 0.1 * F / P.mass


@pytest.mark.parametrize("kind", plants.PLANTS)
def test_steady_surge_speed_is_positive_root_of_damping(kind):
    plant = plants.make_plant(kind, P, dt=0.05)
    T = np.array([[50.0, 50.0]])  # F_u = 100 N, no yaw moment
    traj = _track(plant, duration=80.0, hold=10.0, cmd=T)
    F = 100.0
    root = (-P.X_u + np.sqrt(P.X_u**2 + 4 * P.X_uu * F)) / (2 * P.X_uu)
    assert traj[-1, 3] == pytest.approx(root, rel=1e-8)
    assert traj[-1, 3] == pytest.approx(P.steady_surge_speed(F), rel=1e-12)


@pytest.mark.parametrize("kind", plants.PLANTS)
def test_thrust_saturates_per_thruster(kind):
    h = 1e-6
    plant = plants.make_plant(kind, P, dt=h)
    plant.reset()
    plant.step(np.array([[500.0, -40.0]]))
    assert plant.thrust[0].tolist() == [150.0, -40.0]  # only the port thruster saturates
    u_dot, r_dot = plant.state[0, 3] / h, plant.state[0, 5] / h
    assert u_dot == pytest.approx((150.0 - 40.0) / P.m11, rel=1e-6)
    assert r_dot == pytest.approx(P.lever_arm * (-40.0 - 150.0) / P.m33, rel=1e-6)


@pytest.mark.parametrize("kind", plants.PLANTS)
def test_free_hull_drifts_with_the_current(kind):
    current = np.array([0.4, -0.25])
    plant = plants.make_plant(kind, P, dt=0.02)
    traj = _track(plant, duration=120.0, hold=5.0, cmd=np.zeros((1, 2)), current=current,
                  state=[0, 0, 0.7, 0, 0, 0])
    x, y, psi, u, v, r = traj[-1]
    world_velocity = np.array([u * np.cos(psi) - v * np.sin(psi), u * np.sin(psi) + v * np.cos(psi)])
    np.testing.assert_allclose(world_velocity, current, atol=1e-6)
    assert abs(r) < 1e-9
    # displacement approaches current * t (minus the spin-up lag of a few time constants)
    assert np.linalg.norm(traj[-1, :2] - current * 120.0) < 0.05 * np.linalg.norm(current) * 120.0


def test_fluid_model_supplies_the_munk_and_coriolis_added_mass_terms():
    """With the callback disabled, MuJoCo's qfrc_fluid equals -C_A(nu) nu of the analytic model."""
    model = mjmodel.build_model(P)
    mjmodel.set_hydro_enabled(model, False)
    data = mujoco.MjData(model)
    u, v, r, psi = 1.3, -0.4, 0.25, 0.6
    data.qpos[2] = psi
    data.qvel[:] = [u * np.cos(psi) - v * np.sin(psi), u * np.sin(psi) + v * np.cos(psi), r]
    mujoco.mj_forward(model, data)
    c, s = np.cos(psi), np.sin(psi)
    f = data.qfrc_fluid
    body = np.array([c * f[0] + s * f[1], -s * f[0] + c * f[1], f[2]])
    a_x, a_y = -P.X_udot, -P.Y_vdot
    C_A_nu = np.array([-a_y * v * r, a_x * u * r, (a_y - a_x) * u * v])  # Fossen's C_A(nu) nu
    np.testing.assert_allclose(body, -C_A_nu, rtol=1e-12, atol=1e-12)
    # the geometric virtual masses have been replaced by the identified derivatives
    g = model.geom(mjmodel.HULL).id
    np.testing.assert_allclose(model.geom_fluid[g, 6:8] * model.opt.density, [a_x, a_y])
    assert model.dof_armature[2] == -P.N_rdot


def test_batch_with_per_vehicle_parameters_equals_single_runs():
    """Per-simulation parameters (uncertainty) inside one Batch give the single-run numbers."""
    variants = [P, P.scaled(1.2), P.scaled(0.8)]
    batch = plants.MujocoPlant(variants, n=3)
    batch.reset()
    cmd = np.array([[120.0, 60.0], [100.0, 90.0], [20.0, 80.0]])
    batch.set_current([[0.1, 0.0], [0.0, 0.2], [0.0, 0.0]])
    for _ in range(20):
        batch.step(cmd, nstep=50)
    for i, p in enumerate(variants):
        single = plants.MujocoPlant(p)
        single.reset()
        single.set_current(batch._wind[i, :2])
        for _ in range(20):
            single.step(cmd[i:i + 1], nstep=50)
        np.testing.assert_array_equal(single.state[0], batch.state[i])


def test_analytic_model_matrices_match_paper_eq7():
    prm = dynamics.param_vector(P)
    nu = np.array([0.9, -0.2, 0.1])
    C = dynamics.coriolis_matrix(prm, nu)
    np.testing.assert_allclose(C, [[0, 0, -265 * -0.2], [0, 0, 215 * 0.9], [265 * -0.2, -215 * 0.9, 0]])
    np.testing.assert_allclose(C, -C.T)  # skew-symmetric: C does no work
    D = dynamics.damping_matrix(prm, nu)
    np.testing.assert_allclose(np.diag(D), [70 + 100 * 0.9, 100 + 200 * 0.2, 50 + 100 * 0.1])
    np.testing.assert_allclose(np.diag(dynamics.mass_matrix(prm)), [215, 265, 80])


def test_callback_ignores_other_models():
    hydro.install()
    m = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><joint type='slide' axis='1 0 0'/><geom size='0.1' mass='1'/>"
        "</body></worldbody></mujoco>")
    d = mujoco.MjData(m)
    d.qfrc_applied[0] = 2.0
    mujoco.mj_forward(m, d)
    assert d.qacc[0] == pytest.approx(2.0)
