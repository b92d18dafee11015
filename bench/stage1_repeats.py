"""How often random guesses reach the same first-stage solution: the share a polish cache
keyed by the stage-1 decision vector would serve.

    python bench/stage1_repeats.py --terrain flat --seeds 40 [--jobs 2]
        [--out docs/bench/stage1-repeats-flat.json]

Solves the default method's first stage alone for seeds 0..N-1 and groups the solutions
(single linkage) by the largest difference of their NLP (scaled, O(1)) vectors, at several
tolerances, and by their COT (relative 1e-7, as the study's tables group them). For each
tolerance it reports the number of groups and the share of seeds that repeat an earlier
group (the polishes a cache would save).
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
TOLERANCES = (1e-10, 1e-8, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2)


def _solve(terrain: str, seeds: list) -> list:
    """(seed, verified, COT, scaled x) of the first stage for each seed, one process."""
    from pipeline.compose import compose
    from pipeline.guess import random_guess
    from pipeline.nlp import build_problem
    from pipeline.solve import SolveResult, _run, build_solver

    cfg = compose([f"terrain={terrain}"])
    prob = build_problem(cfg, 0)
    solver = build_solver(prob)
    out = []
    for seed in seeds:
        res = SolveResult(terrain=terrain, formulation="", seed=seed, status="", success=False,
                          verified=False)
        x0 = random_guess(prob, cfg.guess, cfg.base_seed, terrain, seed)
        sol = _run(res, prob, solver, {"x0": x0})
        out.append((seed, bool(res.success), float(res.cot), np.array(sol["x"]).ravel()))
        print(f"seed {seed}: {res.status} COT {res.cot:.9f} ({res.iterations} it)", flush=True)
    return out


def groups(values: list, close) -> list:
    """Single-linkage groups (lists of indices) of ``values`` under ``close(a, b)``."""
    labels = list(range(len(values)))
    for i in range(len(values)):
        for j in range(i):
            if close(values[i], values[j]):
                old, new = labels[i], labels[j]
                labels = [new if k == old else k for k in labels]
    found = {}
    for i, k in enumerate(labels):
        found.setdefault(k, []).append(i)
    return list(found.values())


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terrain", default="flat")
    ap.add_argument("--seeds", type=int, default=40)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    from joblib import Parallel, delayed

    from benchjson import write_json

    chunks = [list(range(a.seeds))[i::a.jobs] for i in range(a.jobs)]
    rows = [r for part in Parallel(n_jobs=a.jobs)(delayed(_solve)(a.terrain, c) for c in chunks)
            for r in part]
    rows = sorted((r for r in rows if r[1]), key=lambda r: r[0])
    xs, cots = [r[3] for r in rows], [r[2] for r in rows]
    by_cot = groups(cots, lambda p, q: abs(p - q) <= 1e-7 * abs(q))
    table = {}
    for tol in TOLERANCES:
        found = groups(xs, lambda p, q, t=tol: np.max(np.abs(p - q)) <= t)
        table[f"{tol:g}"] = {"groups": len(found), "repeat_share": 1 - len(found) / len(xs),
                             "largest": max(len(g) for g in found)}
    print(f"\n{a.terrain}: {len(xs)} successful first stages of {a.seeds} seeds; "
          f"{len(by_cot)} COT groups (1e-7), largest {max(len(g) for g in by_cot)}")
    print(f"{'max |x_i - x_j| <=':>20s}{'groups':>8s}{'repeats':>9s}{'largest':>9s}")
    for tol, t in table.items():
        print(f"{tol:>20s}{t['groups']:>8d}{100 * t['repeat_share']:>8.1f}%{t['largest']:>9d}")
    write_json(a.out or ROOT / "docs" / "bench" / f"stage1-repeats-{a.terrain}.json",
               {"terrain": a.terrain, "seeds": a.seeds, "successful": len(xs),
                "cot_groups": len(by_cot), "by_tolerance": table,
                "cots": dict(zip([r[0] for r in rows], cots))})


if __name__ == "__main__":
    main()
