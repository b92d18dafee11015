"""Behaviour fingerprint of the NLP and of a few solves, to compare two code versions.

``--dump out.npz`` evaluates, for every build (sx, mx, mapped) on flat, a ramp and a
stair, the NLP's bounds, row-block order, f, g, grad f, the constraint Jacobian and the
Lagrangian Hessian at seeded random points, and solves a fixed set of seeds; ``--compare
a.npz b.npz`` prints the largest relative difference of each quantity and exits 1 if any
exceeds 1e-12 (NLP) or 1e-9 (COT), or a status / iteration count differs.
"""
from __future__ import annotations

import os

# one BLAS thread, as in every worker: IPOPT's iteration path depends on it
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402

TERRAINS = ("flat", "ramp_up_0.1", "stair_up")
BUILDS = ("sx", "mx", "mapped")
SOLVES = [("flat", s) for s in range(4)] + [("stair_up", s) for s in range(2)]


def _problem(terrain: str, build: str):
    from pipeline.compose import compose
    try:
        from pipeline.nlp import build_problem
    except ImportError:  # the code before issue 11
        from pipeline.problem import build_problem
    cfg = compose([f"terrain={terrain}", f"solver.build={build}"])
    return build_problem(cfg)


def _nlp_fingerprint(terrain: str, build: str) -> dict:
    prob = _problem(terrain, build)
    x, lam = prob.x, ca.MX.sym("lam", prob.g.shape[0]) if build != "sx" else ca.SX.sym("lam", prob.g.shape[0])
    sig = ca.MX.sym("s") if build != "sx" else ca.SX.sym("s")
    lag = sig * prob.f + ca.dot(lam, prob.g)
    fn = ca.Function("fp", [x, lam, sig], [prob.f, prob.g, ca.gradient(prob.f, x),
                                            ca.jacobian(prob.g, x), ca.hessian(lag, x)[0]])
    rng = np.random.default_rng(12345)
    out = {"lbx": prob.lbx, "ubx": prob.ubx, "lbg": prob.lbg, "ubg": prob.ubg, "scale": prob.scale,
           "blocks": json.dumps([(k, b.offset, list(b.shape)) for k, b in prob.blocks.items()]),
           "rows": json.dumps({k: [(s.start, s.stop) for s in v] for k, v in prob.row_slices.items()})}
    for p in range(3):
        lo = np.where(np.isfinite(prob.lbx), prob.lbx, -2.0)
        hi = np.where(np.isfinite(prob.ubx), prob.ubx, 2.0)
        xv = lo + (hi - lo) * rng.random(prob.lbx.size)
        lv = rng.standard_normal(prob.lbg.size)
        f, g, gf, J, H = fn(xv, lv, 1.0)
        out[f"p{p}_f"] = np.array([float(f)])
        out[f"p{p}_g"] = np.array(g).ravel()
        out[f"p{p}_gradf"] = np.array(gf).ravel()
        for name, M in (("jac", ca.DM(J)), ("hess", ca.DM(H))):
            r, c = M.sparsity().get_triplet()
            out[f"p{p}_{name}_coo"] = np.vstack([r, c, np.array(M.nonzeros())]).astype(float)
            out[f"p{p}_{name}_shape"] = np.array(M.shape)
    return out


def _solve_fingerprint(terrain: str, seed: int) -> dict:
    from pipeline.compose import compose
    from pipeline.solve import solve
    res = solve(compose([f"terrain={terrain}", f"seed={seed}"]))
    return {"status": res.status, "iterations": res.iterations, "cot": res.cot,
            "verified": res.verified, "objective": res.objective}


def dump(path: str) -> None:
    arrays, solves = {}, {}
    for terrain in TERRAINS:
        for build in BUILDS:
            for k, v in _nlp_fingerprint(terrain, build).items():
                arrays[f"{terrain}/{build}/{k}"] = v
            print(f"nlp {terrain} {build} done", flush=True)
    for terrain, seed in SOLVES:
        solves[f"{terrain}/{seed}"] = _solve_fingerprint(terrain, seed)
        print(f"solve {terrain} {seed}: {solves[f'{terrain}/{seed}']}", flush=True)
    arrays["solves"] = json.dumps(solves)
    np.savez_compressed(path, **arrays)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    if a.shape != b.shape:
        return np.inf
    fa, fb = np.nan_to_num(a, posinf=1e300, neginf=-1e300), np.nan_to_num(b, posinf=1e300, neginf=-1e300)
    scale = max(np.max(np.abs(fa), initial=0.0), 1e-300)
    return float(np.max(np.abs(fa - fb), initial=0.0) / scale)


def _dense_diff(a: np.ndarray, b: np.ndarray, shape) -> tuple:
    """Sparse matrices (triplets) compared entry by entry, whatever their patterns."""
    from scipy.sparse import coo_matrix
    shape = tuple(int(v) for v in shape)
    A = coo_matrix((a[2], (a[0].astype(int), a[1].astype(int))), shape=shape).tocsr()
    B = coo_matrix((b[2], (b[0].astype(int), b[1].astype(int))), shape=shape).tocsr()
    return np.abs(A).max() * np.ones(1), (np.abs(A).max() - abs(A - B).max()) * np.ones(1)


def compare(pa: str, pb: str) -> int:
    A, B = np.load(pa), np.load(pb)
    bad = 0
    for key in sorted(A.files):
        if key == "solves":
            continue
        if key not in B.files:
            print(f"MISSING {key}")
            bad += 1
            continue
        a, b = A[key], B[key]
        if key.endswith("_coo"):
            a, b = _dense_diff(a, b, A[key[:-4] + "_shape"])
        if a.dtype.kind in "US":
            same = str(a) == str(b)
            if not same:
                print(f"DIFF   {key}")
                bad += 1
            continue
        r = _rel(a, b)
        flag = "ok  " if r <= 1e-12 else "DIFF"
        bad += r > 1e-12
        print(f"{flag} {key:45s} rel {r:.2e}")
    sa, sb = json.loads(str(A["solves"])), json.loads(str(B["solves"]))
    for k in sa:
        x, y = sa[k], sb.get(k, {})
        ok = (x["status"] == y.get("status") and x["iterations"] == y.get("iterations")
              and abs(x["cot"] - y.get("cot", np.inf)) <= 1e-9 * max(abs(x["cot"]), 1e-12))
        bad += not ok
        print(f"{'ok  ' if ok else 'DIFF'} solve {k}: {x['status']} {x['iterations']} it COT "
              f"{x['cot']:.12g} | {y.get('status')} {y.get('iterations')} it COT {y.get('cot', np.nan):.12g}")
    print("identical" if not bad else f"{bad} differences")
    return 1 if bad else 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dump")
    ap.add_argument("--compare", nargs=2)
    a = ap.parse_args()
    if a.dump:
        dump(a.dump)
    if a.compare:
        sys.exit(compare(*a.compare))


if __name__ == "__main__":
    main()
