"""Is a served polish the computed one? Every seed polished in its own solve, then each
pair of seeds whose first-stage solutions are within the stage cache's tolerance compared.

    python bench/stage_cache.py --terrain flat --seeds 12 [--jobs 2]
        [--out docs/bench/stage-cache-flat.json] [Hydra overrides]
    python bench/stage_cache.py --run runs/table2 [--out docs/bench/stage-cache-run.json]

Each seed runs the default method without a cache (first stage, then the polish). For
every pair (i < j) within a tolerance (the largest difference of the first stages' scaled
NLP vectors), seed j's cached polish would be seed i's: the table gives, per tolerance,
how many seeds a cache serves and, over the served pairs, the largest relative COT
difference and the largest joint-angle difference of the two polished gaits, and whether
both verified. The polish's own spread (every pair of the same COT group, within any
tolerance) is the yardstick a served polish is compared against.

With ``--run``, no solve: the pairs are the polishes a stored run computed itself (record
``polish_source`` empty), each terrain's starts read from the run's stage cache, so a study
checks its own tolerance: per terrain, the table as above and the closest pair of starts
whose polishes end apart (COT differing by more than 1e-4).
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
TOLERANCES = (1e-10, 1e-8, 1e-6, 1e-4, 5e-4, 1e-3, 3e-3, 1e-2)
APART = 1e-4  # relative COT difference of two polishes that end at different gaits


def _solve(terrain: str, seeds: list, overrides: list) -> list:
    """Per seed: (seed, first stage's x, result) of the default method, one process."""
    from pipeline.compose import compose
    from pipeline.nlp import build_problem
    from pipeline.solve import build_solver, solve

    cfg = compose([f"terrain={terrain}", *overrides])
    prob = build_problem(cfg, 0)
    solver = build_solver(prob)
    starts = []

    class Keys:  # records each seed's first-stage solution, serves nothing
        def get(self, index, x):
            starts.append(np.array(x))

        def put(self, *args):
            pass

    out = []
    for seed in seeds:
        res = solve(cfg, seed=seed, prob=prob, solver=solver, cache=Keys())
        x = starts.pop() if starts else None
        print(f"seed {seed}: {res.status} {res.polish_status} verified {res.verified} "
              f"COT {res.stage1_cot:.9f} -> {res.cot:.6f} ({res.polish_iterations} it, "
              f"{res.polish_wall_s:.1f} s)", flush=True)
        out.append((seed, x, res))
    return out


def pair_table(rows: list) -> dict:
    """Per tolerance: seeds served, and the worst COT / q difference over served pairs."""
    table = {}
    for tol in TOLERANCES:
        served, worst_cot, worst_q, both = set(), 0.0, 0.0, True
        for i, (si, xi, ri) in enumerate(rows):
            for sj, xj, rj in rows[i + 1:]:
                if np.max(np.abs(xi - xj)) > tol:
                    continue
                served.add(sj)
                worst_cot = max(worst_cot, abs(rj.cot - ri.cot) / ri.cot)
                worst_q = max(worst_q, float(np.max(np.abs(rj.trajectory["q"]
                                                           - ri.trajectory["q"]))))
                both = both and ri.verified and rj.verified
        table[f"{tol:g}"] = {"served": len(served), "max_cot_rel": worst_cot,
                             "max_q_rad": worst_q, "all_verified": both}
    return table


def closest_apart(rows: list) -> float:
    """The smallest start distance of a pair whose polishes differ by more than APART."""
    d = [float(np.max(np.abs(xi - xj))) for i, (_, xi, ri) in enumerate(rows)
         for _, xj, rj in rows[i + 1:] if abs(rj.cot - ri.cot) > APART * ri.cot]
    return min(d, default=float("inf"))


def run_rows(run: Path) -> dict:
    """Per terrain: (seed, start, result-like) of every polish ``run`` computed itself."""
    from types import SimpleNamespace

    from pipeline.store import load_records, load_trajectories, trajectory_arrays
    from pipeline.store.stage_cache import STAGE_CACHE

    rec = load_records(run)
    out = {}
    for terrain, r in rec[(rec.polish_source == "") & (rec.polish_status == "polished")] \
            .groupby("terrain"):
        rows = []
        for seed, row in r.set_index("seed").sort_index().iterrows():
            key = run / STAGE_CACHE / f"terrain={terrain}" / f"1-{seed}.key.npy"
            if key.exists():
                traj = trajectory_arrays(load_trajectories(run, terrain, [seed]))
                rows.append((int(seed), np.load(key), SimpleNamespace(
                    cot=row.cot, verified=bool(row.verified), trajectory=traj)))
        out[terrain] = rows
    return out


def report_run(run: Path, out: str | None) -> None:
    from benchjson import write_json

    result = {}
    print(f"{'terrain':<15s}{'tol':>8s}{'served':>8s}{'max COT diff':>14s}{'max q diff':>12s}"
          f"{'verified':>10s}{'closest apart':>15s}")
    for terrain, rows in run_rows(run).items():
        table, apart = pair_table(rows), closest_apart(rows)
        result[terrain] = {"computed": len(rows), "by_tolerance": table, "closest_apart": apart}
        for tol, t in table.items():
            print(f"{terrain:<15s}{tol:>8s}{t['served']:>8d}{t['max_cot_rel']:>14.2e}"
                  f"{t['max_q_rad']:>12.2e}{str(t['all_verified']):>10s}{apart:>15.2e}")
    write_json(out or ROOT / "docs" / "bench" / "stage-cache-run.json",
               {"run": str(run), "terrains": result})


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terrain", default="flat")
    ap.add_argument("--seeds", type=int, default=12)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out")
    ap.add_argument("--run", type=Path, help="a stored run with its stage cache: no solve")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides (e.g. nodes=[7,7,7,3])")
    a = ap.parse_args(argv)
    if a.run:
        return report_run(a.run, a.out)
    from joblib import Parallel, delayed

    from benchjson import write_json

    chunks = [list(range(a.seeds))[i::a.jobs] for i in range(a.jobs)]
    rows = [r for part in Parallel(n_jobs=a.jobs)(delayed(_solve)(a.terrain, c, a.overrides) for c in chunks)
            for r in part]
    rows = sorted((r for r in rows if r[1] is not None and r[2].polish_status == "polished"),
                  key=lambda r: r[0])
    table = pair_table(rows)
    cots = [r[2].cot for r in rows]
    print(f"\n{a.terrain}: {len(rows)} polished seeds of {a.seeds}; polished COT "
          f"{min(cots):.6f}-{max(cots):.6f} (spread {100 * (max(cots) / min(cots) - 1):.2f} %)")
    print(f"{'max |x_i - x_j| <=':>20s}{'served':>8s}{'max COT diff':>14s}{'max q diff':>12s}"
          f"{'verified':>10s}")
    for tol, t in table.items():
        print(f"{tol:>20s}{t['served']:>8d}{t['max_cot_rel']:>14.2e}{t['max_q_rad']:>12.2e}"
              f"{str(t['all_verified']):>10s}")
    write_json(a.out or ROOT / "docs" / "bench" / f"stage-cache-{a.terrain}.json",
               {"terrain": a.terrain, "seeds": a.seeds, "overrides": a.overrides,
                "by_tolerance": table,
                "rows": [{"seed": s, "verified": r.verified, "stage1_cot": r.stage1_cot,
                          "cot": r.cot, "polish_iterations": r.polish_iterations,
                          "polish_wall_s": r.polish_wall_s} for s, _, r in rows]})


if __name__ == "__main__":
    main()
