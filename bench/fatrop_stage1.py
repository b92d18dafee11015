"""FATROP on the first stage: the same NLP in stage order, against IPOPT, on the same seeds.

    python bench/fatrop_stage1.py [--terrain flat] [--seeds 3] [--solvers ipopt,fatrop:50,...]
        [--timeout 300] [--out docs/bench/fatrop-stage1.json] [overrides, e.g. nodes=[7,7,7,3]]

A prototype measurement of a Riccati factorisation (FATROP) in place of IPOPT with MUMPS.
The first stage's problem is built as usual (:func:`pipeline.nlp.build_problem`)
and rewritten, not re-derived, into the form FATROP's CasADi interface takes
(``structure_detection: manual``): decision vector [x_0 u_0 x_1 u_1 ... x_N u_N] and
constraint vector [gap_0 path_0 gap_1 path_1 ... path_N] with gap_k: x_{k+1} = F(x_k, u_k).

* **Stages.** One per Hermite-Simpson interval (its start and midpoint nodes) and one per
  domain's last node, in time order.
* **States.** x_k holds the variables of stage k that a row of stage k-1 reads (q, qdot,
  qddot of the interval's start; u where the torque-rate regulariser pairs nodes), the
  globals (every dt_n and the step length d, copied from stage to stage) and a copy of
  node 0's variables that the periodic rows read at the last stage.
* **Controls.** u_k holds the stage's other variables and W_k, a copy of x_{k+1}'s own
  part, so that every row of stage k (defects, impacts, objective terms) reads only
  (x_k, u_k) and the gap is the identity x_{k+1} = [W_k; globals_k; copy_k].
* Fixed variables (inactive contacts' forces, ...) are replaced by their values.
* The objective is the same COT + regulariser (eq. 11) written as a sum of stage terms, each
  on its stage's copy of dt and d, so that the Hessian is block diagonal; the script checks
  that the sum equals the built objective.

For each seed: IPOPT on the built problem (today's solve), IPOPT on the stage-ordered
problem (the rewrite's own effect) and FATROP on it, from the same random guess. Prints
iterations, seconds, ms per iteration, the COT, and the largest violation of the built
problem's rows at the mapped-back solution, then a summary per solver; writes the JSON.
Each solve runs in a forked child with a time limit (a solver that does not return is a
measurement too). ``fatrop:<n>`` caps FATROP's iterations at n.
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import multiprocessing  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402

from benchjson import write_json  # noqa: E402
from pipeline.collocation import simpson_weights  # noqa: E402
from pipeline.compose import compose  # noqa: E402
from pipeline.guess import random_guess  # noqa: E402
from pipeline.ipopt import build_solver, solver_rows, stage_options  # noqa: E402
from pipeline.names import BY_NAME, PER_DOMAIN, PER_INTERVAL, PER_NODE  # noqa: E402
from pipeline.nlp import build_problem  # noqa: E402

GLOBAL = -1


def node_stages(sched):
    """Stage of every node: an interval's start and midpoint share one, a domain's last
    node has its own."""
    of, s = {}, 0
    for n in range(sched.n_domains):
        for iv in [iv for iv in sched.intervals if iv.n == n]:
            of[iv.k0] = of[iv.km] = s
            s += 1
        of[sched.domain_nodes(n).stop - 1] = s
        s += 1
    return of, s


def variable_stages(prob, of):
    """Stage owning every entry of x (GLOBAL: dt and d)."""
    sched = prob.schedule
    pre_of_domain = {t.post_domain: t.pre for t in sched.transitions}
    owner = np.empty(prob.x.shape[0], dtype=int)
    for i, lab in enumerate(prob.var_labels):
        cols = BY_NAME[lab.family].columns
        if cols == PER_NODE:
            owner[i] = of[lab.index]
        elif lab.family in ("imp_t", "imp_n"):
            owner[i] = of[pre_of_domain[lab.index]]
        elif cols == PER_INTERVAL:
            owner[i] = of[sched.intervals[lab.index].k0]
        else:
            assert cols == PER_DOMAIN or lab.family == "step", lab
            owner[i] = GLOBAL
    return owner


def objective_terms(prob):
    """The objective (eq. 11, the stage's ``rate`` regulariser) as terms with the node each
    belongs to; their sum is ``prob.f`` (checked by the caller)."""
    f, sched, geom = prob.cfg.formulation, prob.schedule, prob.geom
    assert f.regulariser == "rate" and f.cot_quadrature_points == 0, "first stage only"
    phys = prob.x * ca.DM(prob.scale)
    v = {name: ca.reshape(phys[b.offset:b.offset + b.size], b.shape[0], b.shape[1])
         for name, b in prob.blocks.items()}
    travel = v["step"][0, 0]
    terms = []
    for n, domain in enumerate(sched.domains):
        nodes = list(range(sched.n_nodes))[sched.domain_nodes(n)]
        w = simpson_weights(domain.nodes, 1.0)
        dt = v["dt"][n]
        for j, k in enumerate(nodes):
            power = ca.sum1(v["pow_pos"][:, k] + v["pow_neg"][:, k])
            acc = ca.sumsqr(v["ddq"][:, k])
            term = dt * w[j] * (power / (geom.weight * travel) + f.reg_acceleration * acc)
            if j + 1 < len(nodes):
                du = v["u"][:, nodes[j + 1]] - v["u"][:, k]
                term += f.reg_torque_rate * ca.sumsqr(du) / (0.5 * dt)
            terms.append((k, term))
    return terms


def row_stages(prob, exprs, owner, fixed, N):
    """Stage of every row of ``exprs`` (constraints, then objective terms), the variables
    each stage's state must hold for the stage before it (``linking``) and node 0's
    variables the last stage reads through its copy (``periodic``)."""
    sp = ca.Function("rows", [prob.x], [exprs]).sparsity_jac(0, 0)
    colind, rowidx = sp.get_ccs()
    deps = defaultdict(list)  # row -> free, non-global variables it reads
    for i in range(sp.size2()):
        if not fixed[i] and owner[i] != GLOBAL:
            for r in rowidx[colind[i]:colind[i + 1]]:
                deps[r].append(i)
    stage = np.full(exprs.shape[0], N)
    linking = [set() for _ in range(N + 1)]
    periodic = set()
    for r in range(exprs.shape[0]):
        st = owner[deps[r]] if deps[r] else np.array([N])
        lo, hi = int(st.min()), int(st.max())
        if hi - lo <= 1:
            stage[r] = lo
            linking[hi].update(i for i in deps[r] if owner[i] == hi and hi != lo)
        else:  # a periodic row: the last stage reads node 0 through its copy
            assert lo == 0 and set(st.tolist()) <= {0, hi}, (r, sorted(set(st.tolist())))
            stage[r] = hi
            periodic.update(i for i in deps[r] if owner[i] == 0)
    return stage, linking, sorted(periodic)


def layout(owner, fixed, linking, periodic, glob, N):
    """Per stage (state entries, control entries), each entry (kind, index in x): ``own``
    the variable itself, ``copy_g``/``copy_c``/``copy_w`` its copy as a global, as node 0's
    periodic copy, as the next stage's state."""
    out = []
    for s in range(N + 1):
        state = ([("own", i) for i in glob + periodic] if s == 0 else
                 [("copy_g", i) for i in glob] + [("own", i) for i in sorted(linking[s])]
                 + [("copy_c", i) for i in periodic])
        own_state = {i for k, i in state if k == "own"}
        ctrl = [("own", i) for i in np.flatnonzero(owner == s)
                if not fixed[i] and i not in own_state]
        if s < N:
            ctrl += [("copy_w", i) for i in sorted(linking[s + 1])]
        out.append((state, ctrl))
    return out


def stage_view(prob, z, index, primary, owner, fixed, s):
    """x as stage s reads it: its own variables, its copies, fixed values (0: not read)."""
    ent = []
    for i in range(prob.x.shape[0]):
        if fixed[i]:
            ent.append(ca.SX(float(prob.lbx[i])))
        elif owner[i] == GLOBAL:
            ent.append(z[index[(s, "own" if s == 0 else "copy_g", i)]])
        elif owner[i] == s:
            ent.append(z[primary[i]])
        elif owner[i] == s + 1 and (s, "copy_w", i) in index:
            ent.append(z[index[(s, "copy_w", i)]])
        elif owner[i] == 0 and (s, "copy_c", i) in index:
            ent.append(z[index[(s, "copy_c", i)]])
        else:
            ent.append(ca.SX(0.0))
    return ca.vertcat(*ent)


def gap_rows(z, index, lay, s):
    """x_{s+1} - [its sources in stage s]: the identity gap (= 0)."""
    rows = []
    for kind, i in lay[s + 1][0]:
        src = {"copy_g": "own" if s == 0 else "copy_g", "own": "copy_w",
               "copy_c": "own" if s == 0 else "copy_c"}[kind]
        rows.append(z[index[(s + 1, kind, i)]] - z[index[(s, src, i)]])
    return rows


def stage_problem(prob):
    """The stage-ordered NLP (module docstring) and the maps between it and ``prob``'s x."""
    of, n_stages = node_stages(prob.schedule)
    N = n_stages - 1
    owner = variable_stages(prob, of)
    fixed = prob.lbx == prob.ubx
    rows = solver_rows(prob)
    g, plbg, pubg = prob.g[rows.tolist()], prob.lbg[rows], prob.ubg[rows]
    terms = [t for _, t in objective_terms(prob)]
    stage, linking, periodic = row_stages(prob, ca.vertcat(g, *terms), owner, fixed, N)
    glob = [i for i in range(len(owner)) if owner[i] == GLOBAL and not fixed[i]]
    lay = layout(owner, fixed, linking, periodic, glob, N)
    z_names = [(s, kind, i) for s, (st, ct) in enumerate(lay) for kind, i in st + ct]
    index = {name: k for k, name in enumerate(z_names)}
    primary = {i: k for k, (_, kind, i) in enumerate(z_names) if kind == "own"}
    z = ca.SX.sym("z", len(z_names))
    G, lbg, ubg, eq, fz = [], [], [], [], 0
    for s in range(n_stages):
        X = stage_view(prob, z, index, primary, owner, fixed, s)
        if s < N:
            gaps = gap_rows(z, index, lay, s)
            G += gaps
            lbg += [0.0] * len(gaps)
            ubg += [0.0] * len(gaps)
            eq += [True] * len(gaps)
        mine = np.flatnonzero(stage[:g.shape[0]] == s)
        if mine.size:
            G.append(ca.substitute(g[mine.tolist()], prob.x, X))
            lbg.extend(plbg[mine]), ubg.extend(pubg[mine])
            eq.extend(bool(v) for v in plbg[mine] == pubg[mine])
        my_terms = [t for r, t in enumerate(terms) if stage[g.shape[0] + r] == s]
        if my_terms:
            fz += ca.substitute(ca.sum1(ca.vertcat(*my_terms)), prob.x, X)
    lbz = np.array([prob.lbx[i] if k == "own" else -np.inf for _, k, i in z_names])
    ubz = np.array([prob.ubx[i] if k == "own" else np.inf for _, k, i in z_names])
    return dict(z=z, f=fz, g=ca.vertcat(*G), lbg=np.array(lbg), ubg=np.array(ubg), eq=eq,
                lbz=lbz, ubz=ubz, src=np.array([i for _, _, i in z_names]), primary=primary,
                fixed=fixed, N=N, nx=[len(st) for st, _ in lay],
                nu=[len(ct) for _, ct in lay],
                ng=[int(np.sum(stage[:g.shape[0]] == s)) for s in range(n_stages)])


def fatrop_solver(sp, cfg, max_iter):
    """FATROP on the stage-ordered NLP, with IPOPT's tolerances of the stage."""
    opts = {"structure_detection": "manual", "N": sp["N"], "nx": sp["nx"], "nu": sp["nu"],
            "ng": sp["ng"], "equality": sp["eq"], "print_time": False,
            "fatrop": {"max_iter": max_iter, "tol": cfg.solver.tol,
                       "mu_init": cfg.solver.mu_init, "print_level": 0}}
    return ca.nlpsol("fatrop", "fatrop", {"x": sp["z"], "f": sp["f"], "g": sp["g"]}, opts)


def back(sp, prob, zv):
    """The built problem's x of a stage-ordered solution."""
    x = np.where(sp["fixed"], prob.lbx, 0.0)
    for i, k in sp["primary"].items():
        x[i] = zv[k]
    return x


def violation(prob, x):
    gv = np.array(ca.Function("g", [prob.x], [prob.g])(x)).ravel()
    lo = np.where(np.isfinite(prob.lbg), prob.lbg - gv, 0)
    hi = np.where(np.isfinite(prob.ubg), gv - prob.ubg, 0)
    xb = np.maximum(np.maximum(prob.lbx - x, x - prob.ubx), 0)
    return float(max(np.max(np.maximum(lo, hi)), xb.max()))


def run(name, solver, x0, bounds, prob, sp=None):
    t0 = time.perf_counter()
    sol = solver(x0=x0, **bounds)
    wall = time.perf_counter() - t0
    st = solver.stats()
    xv = np.array(sol["x"]).ravel()
    x = back(sp, prob, xv) if sp is not None else xv
    cot = float(prob.objective_terms(x)[0])
    it = int(st.get("iter_count", 0))
    fat = st.get("fatrop", {})
    extra = ({"search_direction_share": fat["compute_sd_time"] / fat["time_total"]}
             if fat.get("time_total") else {})
    return {**extra, "solver": name, "status": str(st.get("return_status")), "iterations": it,
            "wall_s": wall, "ms_per_iteration": 1e3 * wall / max(it, 1), "cot": cot,
            "objective": float(sol["f"]), "max_violation": violation(prob, x)}


def build(terrain, overrides, names, max_iter):
    """The built problem, its stage-ordered rewrite and the solvers ``names``."""
    cfg = compose([f"terrain={terrain}", *overrides])
    t0 = time.perf_counter()
    prob = build_problem(cfg, 0)
    sp = stage_problem(prob)
    info = {"build_and_rewrite_s": time.perf_counter() - t0,
            "sizes": {"x": int(prob.x.shape[0]), "z": int(sp["z"].shape[0]), "N": sp["N"],
                      "nx": sp["nx"], "nu": sp["nu"], "ng": sp["ng"]}}
    xr = np.random.default_rng(0).uniform(0.5, 1.5, prob.x.shape[0])
    xr[sp["fixed"]] = prob.lbx[sp["fixed"]]
    info["objective_check"] = [float(ca.Function("fx", [prob.x], [prob.f])(xr)),
                               float(ca.Function("fz", [sp["z"]], [sp["f"]])(xr[sp["src"]]))]
    solvers = {}
    for name in names:
        if name == "ipopt":
            solvers[name] = build_solver(prob)
        elif name == "ipopt_staged":
            solvers[name] = ca.nlpsol("staged", "ipopt", {"x": sp["z"], "f": sp["f"],
                                                         "g": sp["g"]}, stage_options(prob.stage))
        else:  # fatrop or fatrop:<max_iter>
            cap = int(name.split(":")[1]) if ":" in name else max_iter
            solvers[name] = fatrop_solver(sp, prob.stage.cfg, cap)
    return cfg, prob, sp, solvers, info


def solve_one(cfg, prob, sp, name, solver, seed):
    """One solve from the seed's random guess (the rewrite's solvers on its mapped start)."""
    x0 = random_guess(prob, cfg.guess, cfg.base_seed, cfg.terrain.name, seed)
    rows = solver_rows(prob)
    if name == "ipopt":
        return run(name, solver, x0, dict(lbx=prob.lbx, ubx=prob.ubx, lbg=prob.lbg[rows],
                                          ubg=prob.ubg[rows]), prob)
    return run(name, solver, x0[sp["src"]], dict(lbx=sp["lbz"], ubx=sp["ubz"], lbg=sp["lbg"],
                                                 ubg=sp["ubg"]), prob, sp)


def in_child(fn, timeout):
    """``fn()`` in a forked process: its value, or the reason there is none (a solver that
    does not return, or raises, is a measurement too)."""
    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)

    def target():
        try:
            send.send(fn())
        except Exception as exc:  # noqa: BLE001 - reported as the solve's status
            send.send(f"raised {type(exc).__name__}: {str(exc)[-200:]}")

    proc = ctx.Process(target=target)
    proc.start()
    out = recv.recv() if recv.poll(timeout) else f"no return within {timeout:.0f} s"
    proc.terminate()
    proc.join()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terrain", default="flat")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--solvers", default="ipopt,ipopt_staged,fatrop:50,fatrop")
    ap.add_argument("--fatrop-max-iter", type=int, default=500)
    ap.add_argument("--timeout", type=float, default=300.0, help="s per solve")
    ap.add_argument("--out", default="docs/bench/fatrop-stage1.json")
    ap.add_argument("overrides", nargs="*")
    a = ap.parse_args()
    cfg, prob, sp, solvers, info = build(a.terrain, a.overrides, a.solvers.split(","),
                                         a.fatrop_max_iter)
    print(f"x {prob.x.shape[0]} -> z {sp['z'].shape[0]}, N {sp['N']}, nx {max(sp['nx'])}, "
          f"nu {max(sp['nu'])}, ng {max(sp['ng'])}; objective check {info['objective_check']}")
    out = []
    for seed in range(a.seeds):
        for name, solver in solvers.items():
            r = in_child(lambda: solve_one(cfg, prob, sp, name, solver, seed), a.timeout)
            if isinstance(r, str):
                r = {"solver": name, "status": r, "iterations": None, "wall_s": math.nan}
            out.append({**r, "seed": seed})
            print(f"seed {seed} {name:13s} {r['status'][:28]:28s} it {r['iterations']!s:>5s} "
                  f"{r['wall_s']:7.2f} s {r.get('ms_per_iteration', math.nan):6.1f} ms/it "
                  f"cot {r.get('cot', math.nan):.6f} viol {r.get('max_violation', math.nan):.1e}",
                  flush=True)
    print(f"{'solver':13s} {'converged':>9s} {'median ms/it':>12s}")
    for name in solvers:
        rs = [r for r in out if r["solver"] == name]
        ms = [r["ms_per_iteration"] for r in rs if "ms_per_iteration" in r]
        ok = sum(r["status"] == "Solve_Succeeded" for r in rs)
        med = statistics.median(ms) if ms else math.nan
        print(f"{name:13s} {ok:>5d}/{len(rs):<3d} {med:12.1f}")
    write_json(a.out, {"terrain": a.terrain, "overrides": a.overrides,
                       "fatrop_max_iter": a.fatrop_max_iter, "timeout_s": a.timeout, **info,
                       "rows": out})


if __name__ == "__main__":
    main()
