"""Tests of auv_mj.tuning: SSA (faithful to SSA.m), baselines, minimize, checkpoint/resume."""

from __future__ import annotations

import json
import math
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest
from scipy.optimize import differential_evolution

from auv_mj.errors import ConfigError
from auv_mj.tuning import (
    OPTIMIZERS,
    DifferentialEvolution,
    RandomSearch,
    SalpSwarm,
    load_optimizer,
    make_optimizer,
    minimize,
    run_optimizer,
    ssa_c1,
)
from auv_mj.tuning.benchmarks import BENCHMARKS, ackley, rastrigin, rosenbrock, sphere

SEEDS = range(10)
N_SSA, L_SSA = 30, 200

# (function, d, bound on the median best cost over SEEDS, bound on the worst seed).
# Measured with a correct SSA (N=30, L=200, seeds 0-9): see the report in the PR.
SSA_LEVELS = [
    ("sphere", 2, 1e-9, 1e-9),         # correct: median 3.5e-12, max 1.7e-11
    ("sphere", 5, 1e-8, 1e-8),         # 2.2e-10, 3.9e-10
    ("sphere", 10, 1e-7, 1e-6),        # 2.4e-9, 1.0e-8
    ("rastrigin", 2, 1e-6, 2.0),       # 3.1e-12, 0.995 (one seed in the first local minimum)
    ("rastrigin", 5, 9.0, 20.0),       # 4.97, 9.95
    ("rosenbrock", 2, 1e-5, 1e-2),     # 1.9e-10, 4.7e-5
    ("rosenbrock", 5, 10.0, 50.0),     # 2.5, 5.4
    ("ackley", 2, 1e-4, 1e-4),         # 1.8e-6, 5.4e-6
    ("ackley", 5, 1e-3, 3.0),          # 1.1e-5, 1.65
    ("ackley", 10, 4.0, 6.0),          # 1.16, 2.32
]
SSA_LEVELS_NORMALIZED = [
    ("rastrigin", 2, 1e-6, 2.0),       # correct: median 4.4e-12, max 2.4e-11
    ("rosenbrock", 2, 1e-5, 1.0),      # 9.7e-12, 0.077
    ("ackley", 5, 1e-3, 3.0),          # 2.3e-5, 1.65
]


def run_ask_tell(opt, fun):
    """Run `opt` to the end on a vectorised `fun`; return every population asked."""
    asked = []
    while not opt.done:
        x = opt.ask()
        asked.append(x)
        opt.tell(fun(x))
    return asked


def ssa_m_reference(fobj, lb, ub, n, iters, rng):
    """Line-by-line port of Mirjalili's SSA.m with scalar draws.

    Random numbers: the initial positions row by row, then per iteration and per
    leader and dimension c2 followed by c3 (the stream convention of SalpSwarm).
    Returns the list of evaluated populations and the convergence curve.
    """
    dim = len(lb)
    salps = [[rng.random() * (ub[j] - lb[j]) + lb[j] for j in range(dim)] for _ in range(n)]
    populations = [np.array(salps)]
    fitness = [float(fobj(np.array(s))) for s in salps]
    order = sorted(range(n), key=lambda i: fitness[i])  # stable, like MATLAB's sort
    food, food_fit = list(salps[order[0]]), fitness[order[0]]
    curve = [food_fit]
    for l in range(2, iters + 1):
        c1 = 2 * math.exp(-(4 * l / iters) ** 2)
        for i1 in range(1, n + 1):                  # 1-based i as in SSA.m
            i = i1 - 1
            if i1 <= n / 2:
                for j in range(dim):
                    c2 = rng.random()
                    c3 = rng.random()
                    if c3 < 0.5:
                        salps[i][j] = food[j] + c1 * ((ub[j] - lb[j]) * c2 + lb[j])
                    else:
                        salps[i][j] = food[j] - c1 * ((ub[j] - lb[j]) * c2 + lb[j])
            elif i1 > n / 2 and i1 < n + 1:
                point1, point2 = salps[i - 1], salps[i]
                salps[i] = [(point2[j] + point1[j]) / 2 for j in range(dim)]
        for i in range(n):
            salps[i] = [ub[j] if v > ub[j] else (lb[j] if v < lb[j] else v) for j, v in enumerate(salps[i])]
        populations.append(np.array(salps))
        for i in range(n):
            f = float(fobj(np.array(salps[i])))
            if f < food_fit:
                food, food_fit = list(salps[i]), f
        curve.append(food_fit)
    return populations, curve, np.array(food), food_fit


# ----------------------------------------------------------------------------- SSA exactness
@pytest.mark.parametrize(
    "n, bounds, iters",
    [
        (6, [(-5.0, 10.0), (-5.0, 10.0)], 15),       # even N, lb != 0
        (7, [(-3.0, 3.0), (0.5, 4.0), (-1.0, 0.0)], 12),  # odd N: 3 leaders
        (2, [(0.1, 20.0), (0.05, 3.0)], 10),         # smallest N, tuning-like gain box
        (5, [(10.0, 11.0)], 8),                      # box far from 0: leaders mostly clipped
    ],
)
def test_ssa_is_bit_identical_to_ssa_m_transcription(n, bounds, iters):
    lb = [b[0] for b in bounds]
    ub = [b[1] for b in bounds]
    ref_pops, ref_curve, ref_food, ref_fit = ssa_m_reference(
        rosenbrock if len(bounds) > 1 else sphere, lb, ub, n, iters, np.random.default_rng(42))
    opt = SalpSwarm(bounds, population=n, iterations=iters, seed=42)
    asked = run_ask_tell(opt, rosenbrock if len(bounds) > 1 else sphere)
    assert len(asked) == iters
    for k, (a, r) in enumerate(zip(asked, ref_pops, strict=False)):
        assert np.array_equal(a, r), f"population of iteration {k + 1} differs"
    assert [h["best_cost"] for h in opt.history] == ref_curve
    assert np.array_equal(opt.best_x, ref_food) and opt.best_cost == ref_fit


def test_ssa_normalized_is_transcription_on_unit_cube():
    bounds = [(-5.0, 10.0), (1.0, 3.0)]
    lb, ub = np.array(bounds).T

    def to_user(u):
        return np.clip(lb + np.asarray(u) * (ub - lb), lb, ub)

    ref_pops, ref_curve, _, _ = ssa_m_reference(
        lambda u: rosenbrock(to_user(u)), [0.0, 0.0], [1.0, 1.0], 6, 10, np.random.default_rng(3))
    opt = SalpSwarm(bounds, population=6, iterations=10, seed=3, normalize=True)
    asked = run_ask_tell(opt, rosenbrock)
    for a, r in zip(asked, ref_pops, strict=False):
        assert np.array_equal(a, to_user(r))
    assert [h["best_cost"] for h in opt.history] == ref_curve


@pytest.mark.parametrize("n, leaders", [(2, 1), (5, 2), (6, 3), (7, 3), (30, 15)])
def test_ssa_leaders_are_first_half_rounded_down(n, leaders):
    assert SalpSwarm([(0, 1)], population=n, iterations=2, seed=0).leaders == leaders


def test_ssa_c1_schedule_matches_formula():
    L = 37
    for l in range(1, L + 1):
        assert ssa_c1(l, L) == 2 * math.exp(-((4 * l / L) ** 2))
    assert ssa_c1(L, L) == pytest.approx(2 * math.exp(-16))
    opt = SalpSwarm([(-1, 1)] * 2, population=4, iterations=L, seed=1)
    seen = [opt.c1]
    while not opt.done:
        opt.tell(sphere(opt.ask()))
        if not opt.done:
            seen.append(opt.c1)
    assert seen[0] is None  # iteration 1 is the random initial population
    assert seen[1:] == [2 * math.exp(-((4 * l / L) ** 2)) for l in range(2, L + 1)]
    assert all(a > b for a, b in zip(seen[1:], seen[2:], strict=False))


def test_ssa_leader_step_bounded_by_c1():
    """Before clipping a leader lies within c1 * max(|lb|, |ub|) of the food in each dimension."""
    opt = SalpSwarm([(2.0, 3.0)] * 3, population=10, iterations=30, seed=5)
    opt.tell(sphere(opt.ask()))
    for _ in range(20):
        food = opt.food
        x = opt.ask()
        lead = x[: opt.leaders]
        # |step| <= c1 * ub (here 0 < lb < ub), and clipping can only shrink it
        assert np.all(np.abs(lead - food) <= opt.c1 * 3.0 + 1e-12)
        opt.tell(sphere(x))


@pytest.mark.parametrize("name, d, median_max, worst_max", SSA_LEVELS)
def test_ssa_convergence_levels(name, d, median_max, worst_max):
    b = BENCHMARKS[name]
    best = []
    for s in SEEDS:
        res = minimize(b, b.bounds(d), "ssa", N_SSA, L_SSA, seed=s, vectorized=True)
        assert res.nfev == N_SSA * L_SSA and res.success
        best.append(res.fun)
    best = np.array(best)
    assert np.median(best) < median_max, np.sort(best)
    assert best.max() < worst_max, np.sort(best)
    assert best.min() >= b.f_min


@pytest.mark.parametrize("name, d, median_max, worst_max", SSA_LEVELS_NORMALIZED)
def test_ssa_normalized_convergence_levels(name, d, median_max, worst_max):
    b = BENCHMARKS[name]
    best = np.array([
        minimize(b, b.bounds(d), "ssa", N_SSA, L_SSA, seed=s, vectorized=True, normalize=True).fun
        for s in SEEDS
    ])
    assert np.median(best) < median_max, np.sort(best)
    assert best.max() < worst_max, np.sort(best)


@pytest.mark.parametrize("method", sorted(OPTIMIZERS))
@pytest.mark.parametrize("n, iters", [(7, 13), (4, 1), (10, 2)])
def test_history_nfev_and_bounds(method, n, iters):
    bounds = [(-5.0, 10.0), (0.1, 20.0), (-3.0, -1.0)]
    lb, ub = np.array(bounds).T
    opt = make_optimizer(method, bounds, n, iters, seed=11)
    asked = run_ask_tell(opt, rosenbrock)
    assert opt.done and opt.iteration == iters and opt.nfev == n * iters
    for x in asked:
        assert x.shape == (n, 3)
        assert np.all(x >= lb) and np.all(x <= ub)
    hist = opt.history
    assert [h["iteration"] for h in hist] == list(range(1, iters + 1))
    assert [h["nfev"] for h in hist] == [n * k for k in range(1, iters + 1)]
    bests = [h["best_cost"] for h in hist]
    assert all(a >= b for a, b in zip(bests, bests[1:], strict=False))
    assert bests[-1] == opt.best_cost == float(rosenbrock(opt.best_x))
    for h, x in zip(hist, asked, strict=False):
        c = rosenbrock(x)
        assert h["min"] == c.min() and h["max"] == c.max() and h["n_finite"] == n
        assert h["mean"] == pytest.approx(c.mean()) and h["std"] == pytest.approx(c.std())
        assert h["best_cost"] <= h["min"]


def test_ssa_food_is_elitist_and_not_greedy():
    opt = SalpSwarm([(-1, 1)] * 2, population=6, iterations=6, seed=2)
    x1 = opt.ask()
    opt.tell(np.arange(6.0))  # salp 0 is best (cost 0)
    assert np.array_equal(opt.best_x, x1[0]) and opt.best_cost == 0.0
    x2 = opt.ask()
    assert not np.array_equal(x2, x1)  # positions overwritten, no greedy keep-best
    opt.tell(np.full(6, 5.0))          # all worse: food unchanged
    assert np.array_equal(opt.best_x, x1[0]) and np.array_equal(opt.food, x1[0])
    opt.tell(np.array([1.0, 0.0, 0.0, 3.0, 4.0, 5.0]))  # equal is not strictly better
    assert np.array_equal(opt.best_x, x1[0])
    x4 = opt.ask()
    opt.tell(np.array([1.0, 1.0, -1.0, -1.0, 4.0, 5.0]))  # first of the ties wins, like SSA.m
    assert np.array_equal(opt.best_x, x4[2]) and opt.best_cost == -1.0


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_costs_never_become_best(bad):
    for method in OPTIMIZERS:
        opt = make_optimizer(method, [(0, 1)] * 2, 5, 4, seed=0)
        opt.tell([bad] * 5)
        assert opt.best_x is None and opt.best_cost == math.inf
        assert opt.history[0]["n_finite"] == 0 and opt.history[0]["min"] is None
        x2 = opt.ask()
        opt.tell([bad, 3.0, bad, 2.0, bad])
        assert opt.best_cost == 2.0 and np.array_equal(opt.best_x, x2[3])
        opt.tell([bad] * 5)
        assert opt.best_cost == 2.0
        assert opt.history[2]["n_finite"] == 0


def test_all_non_finite_result():
    res = minimize(lambda x: np.nan, [(0, 1)], "ssa", 4, 3, seed=0)
    assert res.x is None and res.fun == math.inf and not res.success and res.status == 1
    assert res.nfev == 12


def test_ask_is_idempotent_and_tell_validates():
    opt = SalpSwarm([(0, 1)] * 3, population=4, iterations=2, seed=0)
    a = opt.ask()
    a[:] = 99.0  # a copy: mutating it changes nothing
    assert np.array_equal(opt.ask(), opt.ask()) and opt.ask().max() <= 1
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        opt.tell(np.zeros(3))
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        opt.tell(np.zeros((4, 1)))
    with pytest.raises(ValueError, match="numeric"):
        opt.tell(["a", "b", "c", "d"])
    opt.tell(np.zeros(4))
    opt.tell(np.zeros(4))
    assert opt.done
    with pytest.raises(RuntimeError, match="done"):
        opt.ask()
    with pytest.raises(RuntimeError, match="done"):
        opt.tell(np.zeros(4))


# ----------------------------------------------------------------------------- determinism
def _result_key(res):
    return res.x.tobytes(), res.fun, res.nfev, [tuple(sorted(h.items())) for h in res.history]


@pytest.fixture(scope="module")
def process_pool():
    with ProcessPoolExecutor(max_workers=2) as pool:
        yield pool


@pytest.mark.parametrize("method", sorted(OPTIMIZERS))
def test_same_result_serial_threads_processes_vectorized(method, process_pool):
    args = dict(bounds=BENCHMARKS["ackley"].bounds(3), method=method, population=8, iterations=6, seed=7)
    ref = minimize(ackley, vectorized=True, **args)
    again = minimize(ackley, vectorized=True, **args)
    serial = minimize(ackley, **args)
    with ThreadPoolExecutor(max_workers=3) as threads:
        threaded = minimize(ackley, executor=threads, **args)
    processes = minimize(ackley, executor=process_pool, **args)
    assert _result_key(ref) == _result_key(again) == _result_key(serial) \
        == _result_key(threaded) == _result_key(processes)
    other = minimize(ackley, vectorized=True, **{**args, "seed": 8})
    assert other.x.tobytes() != ref.x.tobytes()


def test_generator_and_seedsequence_seeds():
    b = [(-1, 1)] * 2
    r1 = minimize(sphere, b, "ssa", 6, 5, seed=np.random.default_rng(3), vectorized=True)
    r2 = minimize(sphere, b, "ssa", 6, 5, seed=3, vectorized=True)
    r3 = minimize(sphere, b, "ssa", 6, 5, seed=np.random.SeedSequence(3), vectorized=True)
    assert r1.x.tobytes() == r2.x.tobytes() == r3.x.tobytes()


def _sometimes_inf(x):
    """Rosenbrock, but inf (and nan) in part of the box, to exercise non-finite costs."""
    c = rosenbrock(x)
    c = np.where(x[..., 0] > 8.0, np.inf, c)
    return np.where(x[..., 1] < -4.5, np.nan, c)


@pytest.mark.parametrize("method, options", [
    ("ssa", {}), ("ssa", {"normalize": True}), ("de", {}), ("de", {"boundary": "clip", "F": 0.7}),
    ("random", {}),
])
@pytest.mark.parametrize("stop_at", [0, 1, 4, 9, 10])
def test_checkpoint_resume_is_bit_identical(method, options, stop_at):
    bounds = [(-5.0, 10.0)] * 3
    full = make_optimizer(method, bounds, 9, 10, seed=123, **options)
    full_asked = run_ask_tell(full, _sometimes_inf)

    part = make_optimizer(method, bounds, 9, 10, seed=123, **options)
    for _ in range(stop_at):
        part.tell(_sometimes_inf(part.ask()))
    text = json.dumps(part.state_dict(), allow_nan=False)  # strict JSON
    state = json.loads(text)
    resumed = load_optimizer(state) if stop_at % 2 else type(part).from_state_dict(state)
    del part
    assert resumed.iteration == stop_at
    rest = run_ask_tell(resumed, _sometimes_inf)
    assert len(rest) == 10 - stop_at
    for a, b in zip(rest, full_asked[stop_at:], strict=False):
        assert np.array_equal(a, b)
    assert resumed.best_cost == full.best_cost
    assert np.array_equal(resumed.best_x, full.best_x)
    assert resumed.history == full.history
    assert resumed.state_dict() == full.state_dict()


def test_resume_through_run_optimizer_and_callback_checkpoints():
    b = BENCHMARKS["rastrigin"].bounds(4)
    checkpoints = []
    full = minimize(rastrigin, b, "ssa", 10, 12, seed=9, vectorized=True,
                    callback=lambda opt: checkpoints.append(json.dumps(opt.state_dict())))
    assert len(checkpoints) == 12
    resumed = run_optimizer(load_optimizer(json.loads(checkpoints[4])), rastrigin, vectorized=True)
    assert resumed.x.tobytes() == full.x.tobytes() and resumed.fun == full.fun
    assert resumed.history == full.history and resumed.nfev == full.nfev == 120


def test_state_dict_encodes_overflowing_statistics():
    opt = RandomSearch([(0, 1)], 3, 3, seed=0)
    opt.tell([1e308, 1.7e308, 1.7e308])  # finite costs whose mean overflows to inf
    h = opt.history[0]
    assert h["mean"] == math.inf and h["max"] == 1.7e308
    text = json.dumps(opt.state_dict(), allow_nan=False)
    clone = RandomSearch.from_state_dict(json.loads(text))
    assert clone.history[0]["mean"] == math.inf
    assert json.dumps(clone.state_dict(), allow_nan=False) == text


def test_mt19937_state_round_trip():
    opt = SalpSwarm([(0, 1)] * 2, 4, 6, seed=np.random.Generator(np.random.MT19937(5)))
    opt.tell(sphere(opt.ask()))
    clone = SalpSwarm.from_state_dict(json.loads(json.dumps(opt.state_dict())))
    assert np.array_equal(run_ask_tell(opt, sphere)[-1], run_ask_tell(clone, sphere)[-1])


def test_state_dict_rejects_other_method_and_garbage():
    state = SalpSwarm([(0, 1)], 4, 3, seed=0).state_dict()
    with pytest.raises(ConfigError, match="method"):
        DifferentialEvolution.from_state_dict(state)
    with pytest.raises(ConfigError, match="version"):
        SalpSwarm.from_state_dict({**state, "version": 99})
    with pytest.raises(ConfigError, match="malformed"):
        SalpSwarm.from_state_dict({k: v for k, v in state.items() if k != "rng"})
    with pytest.raises(ConfigError, match="method must be one of"):
        load_optimizer({"method": "pso"})


# ----------------------------------------------------------------------------- minimize API
def test_minimize_result_fields_args_and_callback_stop():
    seen = []

    def shifted(x, shift, scale):
        return scale * float(np.sum((x - shift) ** 2))

    def cb(opt):
        seen.append(opt.iteration)
        return opt.iteration == 3

    res = minimize(shifted, [(-2, 2)] * 2, "ssa", 6, 10, seed=0, args=(0.5, 2.0), callback=cb)
    assert seen == [1, 2, 3]
    assert res.nit == 3 and res.nfev == 18 and res.status == 99 and not res.success
    assert "callback" in res.message and len(res.history) == 3
    assert res.fun == shifted(res.x, 0.5, 2.0)
    assert res.method == "ssa" and isinstance(res.optimizer, SalpSwarm)

    def stop(opt):
        raise StopIteration

    assert minimize(sphere, [(0, 1)], "random", 3, 5, seed=0, callback=stop).nit == 1
    full = minimize(sphere, [(0, 1)], "random", 3, 5, seed=0)
    assert full.success and full.status == 0 and full.nit == 5 and "5 iterations" in full.message


def test_minimize_vectorized_shape_and_scalar_checks():
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        minimize(lambda X: X, [(0, 1)] * 2, "ssa", 4, 2, seed=0, vectorized=True)
    with pytest.raises(ValueError, match="scalar"):
        minimize(lambda x: x, [(0, 1)] * 2, "ssa", 4, 2, seed=0)


# ----------------------------------------------------------------------------- baselines
def test_de_comparable_to_scipy_at_equal_budget():
    n, iters = 30, 100
    for name, d, level in [("sphere", 5, 1e-3), ("rosenbrock", 5, 3.0)]:
        b = BENCHMARKS[name]
        lb, ub = np.array(b.bounds(d)).T
        ours, theirs = [], []
        for s in range(5):
            r = minimize(b, b.bounds(d), "de", n, iters, seed=s, vectorized=True, F=0.5, CR=0.9)
            assert r.nfev == n * iters
            ours.append(r.fun)
            rng = np.random.default_rng(100 + s)
            init = rng.random((n, d)) * (ub - lb) + lb
            sr = differential_evolution(
                lambda x, b=b: float(b(x)), b.bounds(d), strategy="rand1bin", maxiter=iters - 1,
                init=init, mutation=0.5, recombination=0.9, tol=0, atol=0, polish=False,
                updating="deferred", rng=rng)
            assert sr.nfev <= n * iters
            theirs.append(sr.fun)
        mo, mt = np.median(ours), np.median(theirs)
        assert mo < level and mt < level, (name, ours, theirs)
        # same order of magnitude (measured: sphere 1.4e-6 vs 2.6e-6, rosenbrock 0.66 vs 0.82)
        assert 0.05 < mo / mt < 20, (name, ours, theirs)


def test_baselines_reach_sensible_levels():
    sp = BENCHMARKS["sphere"]
    de = [minimize(sp, sp.bounds(5), "de", 30, 100, seed=s, vectorized=True).fun for s in range(3)]
    rnd = [minimize(sp, sp.bounds(2), "random", 30, 100, seed=s, vectorized=True).fun for s in range(5)]
    assert max(de) < 1e-3
    assert max(rnd) < 100.0  # 3000 uniform samples of [-100, 100]^2: expect about 4
    rnd5 = minimize(sp, sp.bounds(5), "random", 30, 100, seed=0, vectorized=True).fun
    ssa5 = minimize(sp, sp.bounds(5), "ssa", 30, 100, seed=0, vectorized=True).fun
    assert ssa5 < 1e-3 * rnd5 and max(de) < 1e-3 * rnd5


def test_de_selection_is_greedy():
    opt = DifferentialEvolution([(-1, 1)] * 2, population=5, iterations=4, seed=0)
    opt.tell(np.array([3.0, 1.0, 4.0, 1.0, 5.0]))
    pop = opt._pop.copy()
    trials = opt.ask()
    opt.tell(np.array([2.0, 9.0, 4.0, 0.0, 9.0]))  # replace 0 (better), 2 (equal), 3; keep 1, 4
    expect = pop.copy()
    expect[[0, 2, 3]] = trials[[0, 2, 3]]
    assert np.array_equal(opt._pop, expect)
    assert opt._pop_costs.tolist() == [2.0, 1.0, 4.0, 0.0, 5.0]
    assert opt.best_cost == 0.0 and np.array_equal(opt.best_x, trials[3])


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize("kwargs, match", [
    (dict(name="pso"), "method must be one of ssa, de, random"),
    (dict(name="ssa", population=1), "population must be an integer >= 2"),
    (dict(name="de", population=3), "population must be an integer >= 4"),
    (dict(name="random", population=0), "population must be an integer >= 1"),
    (dict(name="ssa", population=2.5), "population must be an integer"),
    (dict(name="ssa", population=True), "population must be an integer"),
    (dict(name="ssa", iterations=0), "iterations must be an integer >= 1"),
    (dict(name="ssa", bounds=[(1.0, 1.0)]), r"bounds\[0\] must be finite with lb < ub"),
    (dict(name="ssa", bounds=[(0, 1), (2.0, 1.0)]), r"bounds\[1\] must be finite with lb < ub"),
    (dict(name="de", bounds=[(0, np.inf)]), r"bounds\[0\] must be finite"),
    (dict(name="ssa", bounds=[(0, np.nan)]), r"bounds\[0\] must be finite"),
    (dict(name="ssa", bounds=[]), r"shape \(d, 2\)"),
    (dict(name="ssa", bounds=[1, 2, 3]), r"shape \(d, 2\)"),
    (dict(name="ssa", bounds=[("a", "b")]), "pairs of numbers"),
    (dict(name="ssa", seed=-1), "seed must be None, an integer >= 0"),
    (dict(name="ssa", seed="x"), "seed must be"),
    (dict(name="ssa", normalize="yes"), "normalize must be true or false"),
    (dict(name="ssa", F=0.5), "unknown option 'F' for method 'ssa' \\(allowed: normalize\\)"),
    (dict(name="random", normalize=True), "unknown option 'normalize' for method 'random'"),
    (dict(name="de", F=0.0), r"F must be a number in \(0.0, 2.0\]"),
    (dict(name="de", F=2.5), r"F must be a number in \(0.0, 2.0\]"),
    (dict(name="de", CR=-0.1), r"CR must be a number in \[0.0, 1.0\]"),
    (dict(name="de", CR=float("nan")), r"CR must be a number in \[0.0, 1.0\]"),
    (dict(name="de", boundary="wrap"), "boundary must be one of reinit, clip"),
])
def test_make_optimizer_validation(kwargs, match):
    args = dict(bounds=[(0.0, 1.0)], population=10, iterations=5, seed=0)
    args.update(kwargs)
    name = args.pop("name")
    with pytest.raises(ConfigError, match=match) as err:
        make_optimizer(name, **args)
    assert "\n" not in str(err.value)


def test_classes_validate_directly_and_accept_scipy_bounds():
    from scipy.optimize import Bounds

    with pytest.raises(ConfigError):
        SalpSwarm([(0, 1)], population=1)
    with pytest.raises(ConfigError):
        DifferentialEvolution([(0, 1)], population=3)
    with pytest.raises(ConfigError):
        RandomSearch([(0, 1)], iterations=0)
    opt = SalpSwarm(Bounds([0, -1], [1, 1]), population=4, iterations=2, seed=0)
    assert opt.bounds.tolist() == [[0.0, 1.0], [-1.0, 1.0]] and opt.dim == 2
    assert "SalpSwarm(dim=2" in repr(opt)
    assert OPTIMIZERS == {"ssa": SalpSwarm, "de": DifferentialEvolution, "random": RandomSearch}


def test_benchmark_data():
    for b in BENCHMARKS.values():
        for d in (2, 5):
            assert b(b.x_min(d)) == pytest.approx(b.f_min, abs=1e-12)
            x = np.random.default_rng(0).uniform(b.lower, b.upper, (4, 3, d))
            assert b(x).shape == (4, 3)
            assert np.array_equal(b(x)[1], np.array([b(row) for row in x[1]]))
            assert np.all(b(x) > b.f_min)
            assert b.bounds(d) == [(b.lower, b.upper)] * d
    assert BENCHMARKS["rastrigin"].bounds(1) == [(-5.12, 5.12)]
    with pytest.raises(ValueError):
        rosenbrock(np.zeros(1))
    with pytest.raises(ValueError):
        BENCHMARKS["rosenbrock"].bounds(1)
