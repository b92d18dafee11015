"""Per-solve speed of two code versions on the same seeds, side by side in one run.

    python bench/solve_speed.py --before /work/frozen-main [--after .] [--terrain flat]
        [--seeds 8] [extra Hydra overrides for both]

Each version is a source tree (e.g. a frozen worktree of main and the working tree), run
in its own subprocess with that tree first on ``sys.path``, both at once, one core each,
so that both see the same machine load. Each builds its first stage's problem and solver
once and solves the seeds in order with its own defaults. Prints per stage the median
seconds and iterations, ms per iteration, the verified rate and the median COT of each
version and their ratios (before / after), and writes docs/bench/solve-speed.json.
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):  # one BLAS thread, as in a worker
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
KEYS = ("status", "verified", "polish_status", "cot", "iterations", "wall_s", "build_s",
        "stage1_iterations", "stage1_wall_s", "polish_iterations", "polish_wall_s")


def worker(overrides: list, seeds: list, out: str) -> None:
    """Solve ``seeds`` with this tree's code (one problem and solver), rows to ``out``."""
    import pipeline
    from pipeline.compose import compose
    from pipeline.solve import solve

    cfg = compose(overrides)
    rows, prob, solver = [], None, None
    for seed in seeds:
        if prob is None:  # the first solve builds; the others reuse (as a sweep worker)
            from pipeline.nlp import build_problem
            from pipeline.solve import build_solver
            t0 = time.perf_counter()
            prob = build_problem(cfg)
            solver = build_solver(prob) if "method" in cfg.__dict__ else \
                build_solver(prob, cfg.solver, cfg.paths.runs)
            build = time.perf_counter() - t0
        res = solve(cfg, seed=seed, prob=prob, solver=solver)
        rows.append({"seed": seed, **{k: getattr(res, k) for k in KEYS}, "build_s": build})
        print(f"seed {seed}: {res.status} it={res.iterations} wall={res.wall_s:.1f}s "
              f"cot={res.cot:.6f}", flush=True)
    Path(out).write_text(json.dumps({"tree": str(Path(list(pipeline.__path__)[0]).parent),
                                     "rows": rows}, default=str))


def summarize(rows: list) -> dict:
    """Medians per stage, ms per iteration, verified rate, median COT of verified solves."""
    med = (lambda v: float(statistics.median(v)) if v else float("nan"))
    walls, its = sum(r["wall_s"] for r in rows), sum(r["iterations"] for r in rows)
    ok = [r for r in rows if r["verified"]]
    return {"median_wall_s": med([r["wall_s"] for r in rows]),
            "median_stage1_s": med([r["stage1_wall_s"] for r in rows]),
            "median_polish_s": med([r["polish_wall_s"] for r in rows]),
            "median_stage1_iterations": med([r["stage1_iterations"] for r in rows]),
            "median_polish_iterations": med([r["polish_iterations"] for r in rows]),
            "ms_per_iteration": 1e3 * walls / max(1, its),
            "verified_rate": len(ok) / len(rows) if rows else float("nan"),
            "median_cot": med([r["cot"] for r in ok]), "build_s": rows[0]["build_s"]}


def run(trees: dict, overrides: list, seeds: list) -> dict:
    """Both trees at once, one subprocess each; their rows and summaries."""
    tmp = Path(tempfile.mkdtemp(prefix="solve-speed-"))
    procs = {}
    for name, tree in trees.items():
        env = dict(os.environ, PYTHONPATH=str(Path(tree).resolve()))
        cmd = [sys.executable, __file__, "--worker", str(tmp / f"{name}.json"),
               "--seed-list", ",".join(map(str, seeds)), *overrides]
        procs[name] = subprocess.Popen(cmd, cwd=tree, env=env,
                                       stdout=open(tmp / f"{name}.log", "w"),
                                       stderr=subprocess.STDOUT)
    if any(p.wait() for p in procs.values()):
        raise SystemExit(f"a worker failed; logs in {tmp}")
    out = {}
    for name in trees:
        data = json.loads((tmp / f"{name}.json").read_text())
        out[name] = {"tree": data["tree"], **summarize(data["rows"]), "rows": data["rows"]}
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", help="source tree of the old code")
    ap.add_argument("--after", default=str(ROOT), help="source tree of the new code")
    ap.add_argument("--terrain", default="flat")
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--out", default=str(ROOT / "docs" / "bench" / "solve-speed.json"))
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--seed-list", help=argparse.SUPPRESS)
    ap.add_argument("overrides", nargs="*", help="Hydra overrides for both versions")
    a = ap.parse_args(argv)
    if a.worker:
        return worker(a.overrides, [int(s) for s in a.seed_list.split(",")], a.worker)
    sys.path.insert(0, str(ROOT / "bench"))
    from benchjson import write_json

    seeds = list(range(a.first_seed, a.first_seed + a.seeds))
    t0 = time.perf_counter()
    out = run({"before": a.before, "after": a.after}, [f"terrain={a.terrain}", *a.overrides],
              seeds)
    keys = [k for k in out["before"] if k not in ("tree", "rows")]
    out["ratios"] = {k: out["before"][k] / out["after"][k] if out["after"][k] else float("nan")
                     for k in keys}
    print(f"\n{a.terrain}, seeds {seeds[0]}..{seeds[-1]}, one core per version, "
          f"{time.perf_counter() - t0:.0f} s")
    print(f"{'':26s}{'before':>12s}{'after':>12s}{'before/after':>14s}")
    for k in keys:
        print(f"{k:26s}{out['before'][k]:12.4g}{out['after'][k]:12.4g}{out['ratios'][k]:14.3g}")
    write_json(a.out, {"terrain": a.terrain, "seeds": seeds, "overrides": a.overrides, **out})


if __name__ == "__main__":
    main()
