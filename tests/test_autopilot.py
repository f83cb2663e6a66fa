"""The one autopilot: same commands in every mode, named layouts, heading laws registered from outside."""

import math
import socket
import threading

import numpy as np
import pytest
from numba import njit

import auv_mj.controllers as controllers
from auv_mj.controllers.base import LAW_INPUT, Gain, HeadingLaw, gain_layout
from auv_mj.envs import DM_CONTROL_MISSING
from auv_mj.experiments import hil
from auv_mj.guidance.laws import Guidance, GuidanceConfig
from auv_mj.layout import Layout
from auv_mj.loop.autopilot import OUTPUT, Autopilot
from auv_mj.loop.scenario import load_scenario
from auv_mj.loop.simulation import simulate
from auv_mj.physics.vehicle import load_vehicle

try:
    from auv_mj.envs import dmc
except ModuleNotFoundError:   # Python >= 3.13: no dm-control (labmaze has no wheels)
    dmc = None
needs_dm_control = pytest.mark.skipif(dmc is None, reason=DM_CONTROL_MISSING)

# a disturbed run without measurement noise: the autopilot saw exactly the logged true states
RUN = ["duration=8", "controller.name=sta-sosmc", "disturbance.bias=0.1", "disturbance.current=[0.1, -0.05]",
       "initial_state=[0, 3, 0.4, 0.5, 0, 0]"]


@pytest.fixture(scope="module")
def logged():
    s = load_scenario("paper-ellipse", RUN)
    r = simulate([s])[0]
    states = np.column_stack([r.log[c] for c in ("x", "y", "psi", "u", "v", "r")])
    return s, r, states


def _replay(autopilot, states):
    return np.array([autopilot.command(x[None, :]).array[0] for x in states])


def test_a_fresh_autopilot_replays_the_runs_commands(logged):
    s, r, states = logged
    out = _replay(Autopilot.from_scenarios([s]), states)
    for col in ("thrust_port", "thrust_stbd", "N", "F_u", "sigma", "psi_d", "s"):
        np.testing.assert_array_equal(out[:, OUTPUT.col(col)], r.log[col], err_msg=col)
    assert r.metrics["saturation_fraction"] == pytest.approx(out[:, OUTPUT.col("saturated")].mean())


def test_the_hil_controller_answers_with_the_same_commands(logged):
    """The HIL controller process's loop, driven over UDP (protocol v2) by a scripted plant."""
    from auv_mj.experiments import hil_protocol as proto

    s, r, states = logged
    session = proto.new_session()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    ctrl_sock = hil.bind("127.0.0.1", 0)
    ctrl = ("127.0.0.1", ctrl_sock.getsockname()[1])
    cfg = hil.HILConfig(plant_port=sock.getsockname()[1], controller_port=ctrl[1], timeout=5.0, session=session)
    result = {}
    worker = threading.Thread(target=lambda: result.update(hil.run_controller(s, cfg, sock=ctrl_sock)))
    worker.start()
    answers = []
    try:
        sock.settimeout(0.2)
        for _ in range(50):   # the start-up state, repeated until answered
            sock.sendto(proto.encode(proto.STATE, session, 0, (0.0, *states[0]), proto.HANDSHAKE), ctrl)
            try:
                first = proto.decode(sock.recv(256), session)
                break
            except TimeoutError:
                continue
        assert first.seq == 0
        answers.append(first.values)
        sock.settimeout(5.0)
        for k, x in enumerate(states[1:], start=1):
            sock.sendto(proto.encode(proto.STATE, session, k, (k * s.control_period, *x)), ctrl)
            pkt = proto.decode(sock.recv(256), session)
            assert pkt.seq == k
            answers.append(pkt.values)
    finally:
        sock.sendto(proto.encode(proto.STOP, session, len(states)), ctrl)
        worker.join(10.0)
        sock.close()
    a = np.array(answers)
    C = proto.COMMAND.index
    np.testing.assert_array_equal(a[:, C("thrust_port")], r.log["thrust_port"])
    np.testing.assert_array_equal(a[:, C("thrust_stbd")], r.log["thrust_stbd"])
    np.testing.assert_array_equal(a[:, C("N")], r.log["N"])
    np.testing.assert_array_equal(a[:, C("saturated")], r.log["saturated"])   # HIL reports saturation
    assert result["answered"] == len(states) and result["states"]["duplicated"] == 0


@needs_dm_control
def test_the_dm_control_policy_gives_the_same_commands(logged):
    s, r, states = logged
    env = dmc.load("paper-ellipse", random=0, time_limit=10.0)
    policy = dmc.AutopilotPolicy(env, s)
    ts = env.reset()
    actions = []
    for k, (x, y, psi, u, v, yaw_rate) in enumerate(states):
        c, sn = math.cos(psi), math.sin(psi)
        env.physics.data.qpos[:] = (x, y, psi)
        env.physics.data.qvel[:] = (c * u - sn * v, sn * u + c * v, yaw_rate)
        action = policy(ts if k == 0 else ts._replace(step_type=ts.step_type.MID))
        assert np.all(np.abs(action) <= 1.0)
        actions.append(action * 150.0)        # the action space [-1, 1] spans the +-150 N limits
        np.testing.assert_allclose(policy.last.thrust[0], actions[-1], rtol=0, atol=1e-9)
    a = np.array(actions)
    # the physics round trip body -> world -> body velocities costs ~1e-16 relative
    np.testing.assert_allclose(a[:, 0], r.log["thrust_port"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(a[:, 1], r.log["thrust_stbd"], rtol=0, atol=1e-9)


@needs_dm_control
def test_the_dm_control_task_advances_the_target_with_the_shared_guidance():
    env = dmc.load("paper-ellipse", random=2, time_limit=2.0)
    env.reset()
    assert env.task.s == 0.0     # the target starts at the path's start and moves only with the steps
    g = Guidance(env.task.task.table, GuidanceConfig(speed=1.0), load_vehicle(), 1, 0.05)
    for _k in range(5):
        env.step([80.0 / 150.0, 80.0 / 150.0])
        expected = g.update(env.physics.body_state()[None, :], np.zeros(1))
        assert env.task.s == pytest.approx(expected.s[0] + 0.05 * expected.s_dot[0], abs=1e-12)
    assert env.task.s > 0.2


# -- layouts ----------------------------------------------------------------------------------------

def test_layout_packs_by_name_and_indexes_by_constant():
    L = Layout("demo", ("a", "b", "c"))
    row = L.pack(c=3.0, a=1.0, b=2.0)
    np.testing.assert_array_equal(row, [1.0, 2.0, 3.0])
    assert L.index.b == 1 and L.col("c") == 2 and L.unpack(row) == {"a": 1.0, "b": 2.0, "c": 3.0}
    with pytest.raises(KeyError, match="missing"):
        L.pack(a=1.0)
    with pytest.raises(KeyError, match="unknown"):
        L.pack(a=1.0, b=2.0, c=3.0, d=4.0)

    idx = L.index   # a namedtuple of ints: a compile-time constant inside Numba

    @njit
    def second(x):
        return x[idx.b]

    assert second(row) == 2.0


def test_every_log_column_comes_from_its_declaration(logged):
    from auv_mj.loop.simulation import LOG

    _, r, _ = logged
    assert tuple(r.log) == LOG.fields
    np.testing.assert_allclose(r.log["F_u_applied"], r.log["thrust_port"] + r.log["thrust_stbd"], atol=1e-12)


# -- a heading law registered from a test module ----------------------------------------------------

GAINS = {"k_p": Gain(60.0, "N m/rad", 0.0, 5000.0, "P"), "k_d": Gain(120.0, "N m s/rad", 0.0, 5000.0, "D"),
         "k_i": Gain(0.0, "N m/(rad s)", 0.0, 100.0, "I")}
_G, _I = gain_layout("pid-test", GAINS).index, LAW_INPUT.index


@njit(cache=False)
def _pid_kernel(inp, g, st, rate):
    rate[0] = inp[_I.e]
    return -g[_G.k_p] * inp[_I.e] - g[_G.k_d] * inp[_I.e_dot] - g[_G.k_i] * st[0], math.nan


class PIDTest(HeadingLaw):
    name = "pid-test"
    title = "PID (test)"
    GAINS = GAINS
    STATES = ("int_e",)
    kernel = _pid_kernel


@pytest.fixture
def pid_law():
    controllers.register(PIDTest)
    yield PIDTest
    controllers.registry.unregister(PIDTest.name)


def test_a_law_registered_from_outside_runs_in_the_closed_loop(pid_law):
    base = ["duration=30", "disturbance.preset=paper"]
    pid = simulate([load_scenario("circle", base + ["controller.name=pid-test", "controller.gains.k_i=0"])])[0]
    pd = simulate([load_scenario("circle", base + ["controller.name=pd"])])[0]
    # with k_i = 0 it is the built-in PD (default gains 60, 120): the same trajectory
    np.testing.assert_allclose(pid.log["y"], pd.log["y"], rtol=0, atol=1e-12)
    # its integrator acts: a different run, and its state is the integral of the heading error
    with_i = simulate([load_scenario("circle", base + ["controller.name=pid-test", "controller.gains.k_i=5"])])[0]
    assert np.abs(with_i.log["y"] - pd.log["y"]).max() > 1e-3
    assert "pid-test" in controllers.describe()


# a controller is one file plus one registry line: everything else (tuning ranges, the CLI's help and
# `list controllers`) derives from the law's declaration; here the "file" is this class
TOY_GAINS = {"k_p": Gain(60.0, "N m/rad", 0.0, 5000.0, "P", search=(10.0, 200.0), tuned=2),
             "k_d": Gain(120.0, "N m s/rad", 0.0, 5000.0, "D", search=(20.0, 400.0), tuned=1)}
_TG = gain_layout("toy-pd", TOY_GAINS).index


@njit(cache=False)
def _toy_kernel(inp, g, st, rate):
    return -g[_TG.k_p] * inp[_I.e] - g[_TG.k_d] * inp[_I.e_dot], math.nan


class ToyPD(HeadingLaw):
    name = "toy-pd"
    title = "PD (toy, registered at run time)"
    GAINS = TOY_GAINS
    kernel = _toy_kernel


def test_a_toy_law_registered_at_run_time_runs_tunes_and_is_listed(tmp_path, capsys):
    import tomllib

    from auv_mj import cli
    from auv_mj.tuning.problem import TuningProblem, default_params, search_space

    controllers.register(ToyPD)
    try:
        # runs: with the PD's default gains it is the built-in PD, to round-off
        base = ["duration=20", "disturbance.preset=paper", "dt=0.05"]
        toy = simulate([load_scenario("circle", base + ["controller.name=toy-pd"])])[0]
        pd = simulate([load_scenario("circle", base + ["controller.name=pd"])])[0]
        np.testing.assert_allclose(toy.log["y"], pd.log["y"], rtol=0, atol=1e-12)
        # its tuning space is what it declares (decision variables in the declared order)
        assert default_params("toy-pd") == ("k_d", "k_p")
        assert search_space("toy-pd") == {"k_p": (10.0, 200.0), "k_d": (20.0, 400.0),
                                          "surge.k_p": (0.1, 5.0), "surge.k_i": (0.0, 1.0)}
        problem = TuningProblem(("circle",), "toy-pd", plant="analytic")
        assert problem.params == ("k_d", "k_p") and problem.bounds == ((20.0, 400.0), (10.0, 200.0))
        # tunes (a tiny budget, in-process: the law exists in this process only)
        out = tmp_path / "tune"
        assert cli.main(["tune", "circle", "--controller", "toy-pd", "--population", "4", "--iterations", "2",
                         "--plant", "analytic", "--executor", "serial", "--set", "duration=20",
                         "--out", str(out)]) == 0
        best = tomllib.loads((out / "best.toml").read_text())["controller"]
        assert best["name"] == "toy-pd"
        assert 20.0 <= best["gains"]["k_d"] <= 400.0 and 10.0 <= best["gains"]["k_p"] <= 200.0
        # is listed, and named in the CLI's help
        capsys.readouterr()
        assert cli.main(["list", "controllers"]) == 0
        listed = capsys.readouterr().out
        assert "toy-pd" in listed and "PD (toy, registered at run time): gains k_p, k_d" in listed
        with pytest.raises(SystemExit):
            cli.main(["run", "--help"])
        assert "toy-pd" in capsys.readouterr().out
    finally:
        controllers.unregister(ToyPD.name)
    assert "toy-pd" not in controllers.CONTROLLERS


def test_registering_a_taken_name_fails(pid_law):
    class Other(PIDTest):
        pass

    with pytest.raises(ValueError, match="already registered"):
        controllers.register(Other)
