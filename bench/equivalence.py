"""Behaviour of two code versions side by side: the same NLPs and the same solves, or not.

Each version is a source tree (e.g. a frozen worktree of main and the working tree), run
in its own subprocess with that tree first on ``sys.path``, both at once (one per core).
Each evaluates, for every stage of the default method on flat ground and stair ascent,
the NLP's bounds, f, g, grad f, the constraint Jacobian and the Lagrangian Hessian at
seeded random points, and solves flat seeds 0-3 and stair_up seeds 0-1 with the defaults.
The comparison prints one line per quantity and per solve and writes a JSON file::

    python bench/equivalence.py --before /work/frozen-main --after . \\
        --out docs/bench/equivalence-method.json

It exits 1 if an NLP quantity differs by more than 1e-12 (relative), or a solve's status,
iterations per stage or COT (1e-9 relative) differ.
"""
from __future__ import annotations

import os

# one BLAS thread, as in every worker: IPOPT's iteration path depends on it
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

TERRAINS = ("flat", "stair_up")
SOLVES = [("flat", s) for s in range(4)] + [("stair_up", s) for s in range(2)]
SOLVE_KEYS = ("status", "verified", "polish_status", "iterations", "stage1_iterations",
              "polish_iterations", "cot", "stage1_cot", "objective", "wall_s")


def _stage_problems(terrain: str) -> list:
    """The NLP of every stage of the default method, in either code's API."""
    from pipeline.compose import compose
    from pipeline.nlp import build_problem
    cfg = compose([f"terrain={terrain}"])
    if hasattr(cfg, "method"):  # the method as a list of stages
        return [build_problem(cfg, i) for i in range(len(cfg.method.stages))]
    from pipeline.solve import polish_config  # the polish as solver.polish_* keys
    return [build_problem(cfg), build_problem(polish_config(cfg))]


def _nlp_fingerprint(prob) -> dict:
    import casadi as ca
    lam = ca.SX.sym("lam", prob.g.shape[0])
    lag = prob.f + ca.dot(lam, prob.g)
    fn = ca.Function("fp", [prob.x, lam], [prob.f, prob.g, ca.gradient(prob.f, prob.x),
                                           ca.jacobian(prob.g, prob.x), ca.hessian(lag, prob.x)[0]])
    rng = np.random.default_rng(12345)
    out = {"lbx": prob.lbx, "ubx": prob.ubx, "lbg": prob.lbg, "ubg": prob.ubg, "scale": prob.scale}
    lo = np.where(np.isfinite(prob.lbx), prob.lbx, -2.0)
    hi = np.where(np.isfinite(prob.ubx), prob.ubx, 2.0)
    for p in range(2):
        xv = lo + (hi - lo) * rng.random(prob.lbx.size)
        f, g, gf, J, H = fn(xv, rng.standard_normal(prob.lbg.size))
        out[f"p{p}_f"] = np.array([float(f)])
        out[f"p{p}_g"] = np.array(g).ravel()
        out[f"p{p}_gradf"] = np.array(gf).ravel()
        for name, M in (("jac", ca.DM(J)), ("hess", ca.DM(H))):
            out[f"p{p}_{name}"] = np.array(M.nonzeros())
            out[f"p{p}_{name}_nnz"] = np.array([M.nnz()])
    return out


def _solve(terrain: str, seed: int) -> dict:
    from pipeline.compose import compose
    from pipeline.solve import solve
    res = solve(compose([f"terrain={terrain}", f"seed={seed}"]))
    return {k: getattr(res, k) for k in SOLVE_KEYS}


def dump(path: str) -> None:
    """Write this tree's fingerprint (NLPs and solves) to ``path`` (npz)."""
    import pipeline
    arrays, solves = {"tree": np.array(str(Path(list(pipeline.__path__)[0]).parent))}, {}
    for terrain in TERRAINS:
        for i, prob in enumerate(_stage_problems(terrain)):
            for k, v in _nlp_fingerprint(prob).items():
                arrays[f"{terrain}/stage{i}/{k}"] = v
            print(f"nlp {terrain} stage {i}: {prob.lbx.size} variables", flush=True)
    for terrain, seed in SOLVES:
        solves[f"{terrain}/{seed}"] = _solve(terrain, seed)
        print(f"solve {terrain} {seed}: {solves[f'{terrain}/{seed}']}", flush=True)
    arrays["solves"] = np.array(json.dumps(solves))
    np.savez_compressed(path, **arrays)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    if a.shape != b.shape:
        return np.inf
    fa = np.nan_to_num(a, posinf=1e300, neginf=-1e300)
    fb = np.nan_to_num(b, posinf=1e300, neginf=-1e300)
    scale = max(np.max(np.abs(fa), initial=0.0), 1e-300)
    return float(np.max(np.abs(fa - fb), initial=0.0) / scale)


def _same_solve(x: dict, y: dict) -> bool:
    exact = ("status", "verified", "polish_status", "stage1_iterations", "polish_iterations")
    return (all(x[k] == y.get(k) for k in exact)
            and abs(x["cot"] - y.get("cot", np.inf)) <= 1e-9 * max(abs(x["cot"]), 1e-12))


def compare(pa: str, pb: str) -> dict:
    """Every quantity of two dumps: NLP relative differences and the solves side by side."""
    A, B = np.load(pa), np.load(pb)
    nlp = {k: _rel(A[k], B[k]) if k in B.files else np.inf
           for k in sorted(A.files) if k not in ("solves", "tree")}
    sa, sb = json.loads(str(A["solves"])), json.loads(str(B["solves"]))
    solves = {k: {"before": sa[k], "after": sb.get(k, {}), "same": _same_solve(sa[k], sb.get(k, {}))}
              for k in sa}
    bad = sum(v > 1e-12 for v in nlp.values()) + sum(not v["same"] for v in solves.values())
    return {"before": str(A["tree"]), "after": str(B["tree"]), "nlp_max_rel": nlp,
            "solves": solves, "differences": int(bad)}


def _print(report: dict) -> None:
    worst = max(report["nlp_max_rel"].values(), default=0.0)
    print(f"NLP quantities: {len(report['nlp_max_rel'])}, largest relative difference {worst:.2e}")
    for k, v in report["nlp_max_rel"].items():
        if v > 1e-12:
            print(f"  DIFF {k}: {v:.2e}")
    print(f"{'solve':12s} {'status':16s} {'it st1':>7s} {'it pol':>7s} {'COT before':>16s} "
          f"{'COT after':>16s} {'s before':>8s} {'s after':>8s}  same")
    for k, v in report["solves"].items():
        a, b = v["before"], v["after"]
        print(f"{k:12s} {a['status']:16s} {a['stage1_iterations']:>3d}/{b.get('stage1_iterations', -1):<3d} "
              f"{a['polish_iterations']:>3d}/{b.get('polish_iterations', -1):<3d} {a['cot']:16.12f} "
              f"{b.get('cot', np.nan):16.12f} {a['wall_s']:8.1f} {b.get('wall_s', np.nan):8.1f}  "
              f"{'yes' if v['same'] else 'NO'}")
    print("identical" if not report["differences"] else f"{report['differences']} differences")


def run_trees(before: str, after: str) -> dict:
    """Dump both trees at once (one subprocess each, that tree first on sys.path)."""
    tmp = Path(tempfile.mkdtemp(prefix="equivalence-"))
    procs, paths = [], []
    for name, tree in (("before", before), ("after", after)):
        out = tmp / f"{name}.npz"
        env = dict(os.environ, PYTHONPATH=str(Path(tree).resolve()))
        log = open(tmp / f"{name}.log", "w")
        procs.append(subprocess.Popen([sys.executable, __file__, "--dump", str(out)],
                                      cwd=tree, env=env, stdout=log, stderr=subprocess.STDOUT))
        paths.append(out)
    codes = [p.wait() for p in procs]
    if any(codes):
        raise SystemExit(f"a dump failed ({codes}); logs in {tmp}")
    return compare(*map(str, paths))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dump", help="write this tree's fingerprint (internal)")
    ap.add_argument("--before", help="source tree of the old code")
    ap.add_argument("--after", default=".", help="source tree of the new code")
    ap.add_argument("--out", default="docs/bench/equivalence-method.json")
    a = ap.parse_args()
    if a.dump:
        return dump(a.dump)
    t0 = time.time()
    report = run_trees(a.before, a.after)
    report["wall_s"] = time.time() - t0
    _print(report)
    Path(a.out).write_text(json.dumps(report, indent=1, default=str) + "\n")
    sys.exit(1 if report["differences"] else 0)


if __name__ == "__main__":
    main()
