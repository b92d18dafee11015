"""The optimized builds evaluate the same NLP as the straightforward one (issue 6).

``solver.build`` = sx (default, one SX graph), mx (one MX graph: the baseline) or mapped
(per-node and per-interval functions mapped over the nodes). Rows may come in another order
(mapped groups them by family), so they are compared block by block through
``Problem.row_slices``.
"""
import casadi as ca
import numpy as np
import pytest

from pipeline.compose import compose
from pipeline.nlp import build_problem
from pipeline.solve import build_solver, compiled_nlp, solve, solver_rows

from presets import SMALL


def _row_order(prob):
    return np.concatenate([np.arange(s.start, s.stop) for name in prob.row_slices
                           for s in prob.row_slices[name]])


def _functions(prob):
    order = _row_order(prob).tolist()
    g = prob.g[order]
    lam = ca.DM(np.linspace(-1.0, 1.0, g.shape[0]))
    lagrangian = prob.f + ca.dot(lam, g)
    return ca.Function("check", [prob.x], [prob.f, g, ca.jacobian(g, prob.x),
                                           ca.gradient(prob.f, prob.x),
                                           ca.hessian(lagrangian, prob.x)[0]])


@pytest.fixture(scope="module")
def builds():
    out = {}
    for build in ("sx", "mx", "mapped"):
        cfg = compose(["terrain=ramp_up_0.1", *SMALL, f"solver.build={build}"])
        out[build] = (cfg, build_problem(cfg))
    return out


def test_builds_give_the_same_values_and_derivatives(builds):
    ref_prob = builds["sx"][1]
    rng = np.random.default_rng(0)
    points = [rng.uniform(-1, 1, ref_prob.x.shape[0]) for _ in range(3)]
    ref = [[np.array(ca.densify(v)) for v in _functions(ref_prob)(x)] for x in points]
    for build in ("mx", "mapped"):
        prob = builds[build][1]
        assert prob.x.shape == ref_prob.x.shape
        assert np.array_equal(prob.lbx, ref_prob.lbx) and np.array_equal(prob.ubx, ref_prob.ubx)
        order, ref_order = _row_order(prob), _row_order(ref_prob)
        assert np.array_equal(prob.lbg[order], ref_prob.lbg[ref_order])
        assert np.array_equal(prob.ubg[order], ref_prob.ubg[ref_order])
        fn = _functions(prob)
        for x, expected in zip(points, ref):
            got = [np.array(ca.densify(v)) for v in fn(x)]
            for name, a, b in zip(("f", "g", "jac_g", "grad_f", "hess_l"), got, expected):
                scale = max(1.0, float(np.abs(b).max()))
                assert np.abs(a - b).max() <= 1e-12 * scale, f"{build}: {name} differs"
        # the sparsity is exact: the same structural nonzeros in the same places
        jac = ca.jacobian(prob.g[order.tolist()], prob.x).sparsity()
        ref_jac = ca.jacobian(ref_prob.g[ref_order.tolist()], ref_prob.x).sparsity()
        assert jac == ref_jac, f"{build}: Jacobian sparsity differs"


def test_free_rows_are_not_handed_to_ipopt(builds):
    cfg, prob = builds["sx"]
    rows = solver_rows(prob, cfg.solver)
    free = ~np.isfinite(prob.lbg) & ~np.isfinite(prob.ubg)
    assert rows.size == prob.lbg.size - free.sum() and free.sum() > 0
    assert np.all(np.isfinite(prob.lbg[rows]) | np.isfinite(prob.ubg[rows]))


def test_mx_build_solves_to_the_same_verified_gait(builds, small, first_verified):
    """The baseline build from the same guess converges to the same solution."""
    res, _ = first_verified
    cfg = compose([*SMALL, "solver.build=mx"])
    mx = solve(cfg, seed=res.seed)
    assert mx.verified, (mx.status, mx.failed_checks)
    # the same gait to IPOPT's tolerance (measured 1.4e-4 apart with the sine clearance;
    # another local optimum differs by percents)
    assert mx.cot == pytest.approx(res.cot, rel=1e-3)


@pytest.mark.slow
def test_compiled_library_evaluates_like_the_graph(tmp_path):
    """solver.jit: the cached shared library computes the same Jacobian and Hessian."""
    # -O0: what is tested is the library's numbers, not gcc's optimiser (-O1, the default,
    # spent 60-95 s of the suite's time in gcc)
    cfg = compose([*SMALL, "solver.build=mapped", "solver.jit=true", "solver.jit_flags=[-O0]",
                   f"solver.jit_cache={tmp_path}"])
    prob = build_problem(cfg)
    rows = solver_rows(prob, cfg.solver).tolist()
    nlp = {"x": prob.x, "f": prob.f, "g": prob.g[rows]}
    library = compiled_nlp(nlp, cfg.solver)
    assert compiled_nlp(nlp, cfg.solver) == library  # second call: the cache, no compile
    plain = ca.nlpsol("plain", "ipopt", nlp, {"print_time": False})
    rng = np.random.default_rng(1)
    x = rng.uniform(-1, 1, prob.x.shape[0])
    lam = rng.uniform(-1, 1, len(rows))
    for name, args in (("nlp_jac_g", [x, []]), ("nlp_hess_l", [x, [], 1.0, lam])):
        compiled = ca.external(name, library)
        reference = plain.get_function(name)
        for a, b in zip(compiled.call(args), reference.call(args)):
            a, b = np.array(ca.densify(a)), np.array(ca.densify(b))
            assert np.abs(a - b).max() <= 1e-10 * max(1.0, np.abs(b).max()), name
    # and IPOPT on the compiled library converges from a random guess like the graph does
    graph_cfg = compose(SMALL)
    seed = next(k for k in range(6) if solve(graph_cfg, seed=k).verified)
    res = solve(cfg, seed=seed, prob=prob, solver=build_solver(prob, cfg.solver))
    assert res.verified, (res.status, res.failed_checks)
