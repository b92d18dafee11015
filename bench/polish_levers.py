"""The polish under variants of its stage, from the same first-stage solutions, one run.

    python bench/polish_levers.py --terrain flat --seeds 0 1 2 3 \\
        --variant default= \\
        --variant reg1e-3=method.stages.1.reg_factor=1e-3 \\
        --variant acceptable=+method.stages.1.solver.extra={acceptable_tol:1e-3} \\
        [--out docs/bench/polish-levers-flat.json]

Each seed's first stage (explore) is solved once; every variant (a name and Hydra
overrides, comma-free values, ``;`` between overrides) then runs the default method's later
stages from that same solution, so that the variants differ only in what they change. One
row per (seed, variant): status, kept or not, iterations, seconds, ms per iteration, COT,
integrated COT and their gap; the table prints medians per variant and ratios to the first.
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):  # one BLAS thread, as in a worker
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import copy  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))


def first_stage(overrides: list, seed: int):
    """(problem, result, IPOPT solution) of the first stage for ``seed``."""
    from pipeline.compose import compose
    from pipeline.guess import random_guess
    from pipeline.nlp import build_problem
    from pipeline.solve import SolveResult, _run, build_solver

    cfg = compose(overrides)
    prob = build_problem(cfg, 0)
    res = SolveResult(terrain=cfg.terrain.name, formulation=cfg.formulation.name, seed=seed,
                      status="not_started", success=False, verified=False,
                      method=cfg.method.name)
    x0 = random_guess(prob, cfg.guess, cfg.base_seed, cfg.terrain.name, seed)
    sol = _run(res, prob, build_solver(prob), {"x0": x0})
    return prob, res, sol


def later_stages(overrides: list, prob, first, sol) -> dict:
    """The later stages of ``overrides``' method from the first stage's solution."""
    from pipeline.compose import compose
    from pipeline.solve import _later_stages

    cfg = compose(overrides)
    res = copy.deepcopy(first)
    prob.derived.clear()  # another variant's stage problems must not be reused
    _later_stages(res, cfg, prob, sol)
    its = max(1, res.polish_iterations)
    return {"status": res.polish_status, "verified": bool(res.verified),
            "iterations": res.polish_iterations, "wall_s": res.polish_wall_s,
            "ms_per_iteration": 1e3 * res.polish_wall_s / its, "cot": res.cot,
            "cot_integrated": res.cot_integrated, "stage1_cot": res.stage1_cot,
            "cot_gap": abs(res.cot_integrated - res.cot) / res.cot_integrated,
            "reg_share": res.reg_share}


def _median(rows: list, key: str) -> float:
    values = [r[key] for r in rows]
    return float(statistics.median(values)) if values else float("nan")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terrain", default="flat")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    ap.add_argument("--variant", action="append", required=True,
                    help="name=override;override (the first is the reference)")
    ap.add_argument("--common", default="", help="overrides for every variant (; separated)")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    from benchjson import write_json

    common = [f"terrain={a.terrain}", *[o for o in a.common.split(";") if o]]
    variants = {}
    for spec in a.variant:
        name, _, ov = spec.partition("=")
        variants[name] = [o for o in ov.split(";") if o]
    rows = []
    for seed in a.seeds:
        prob, first, sol = first_stage(common, seed)
        print(f"seed {seed}: first stage {first.status} COT {first.cot:.6f} "
              f"({first.iterations} it, {first.wall_s:.1f} s)", flush=True)
        if not first.success:
            continue
        for name, ov in variants.items():
            row = {"seed": seed, "variant": name, **later_stages(common + ov, prob, first, sol)}
            rows.append(row)
            print(f"  {name:16s} {row['status']:24s} it {row['iterations']:5d} "
                  f"{row['wall_s']:7.1f} s {row['ms_per_iteration']:6.1f} ms/it "
                  f"COT {row['cot']:.6f} gap {100 * row['cot_gap']:.2f} %", flush=True)
    summary = {}
    for name in variants:
        mine = [r for r in rows if r["variant"] == name]
        summary[name] = {k: _median(mine, k) for k in
                         ("iterations", "wall_s", "ms_per_iteration", "cot", "cot_gap")}
        summary[name]["kept"] = sum(r["status"] == "polished" for r in mine)
        summary[name]["verified"] = sum(r["verified"] for r in mine)
    ref = summary[next(iter(variants))]
    print(f"\n{a.terrain}, seeds {a.seeds}: medians (ratio to the first variant)")
    print(f"{'variant':16s}{'kept':>6s}{'iterations':>16s}{'wall s':>16s}{'ms/it':>9s}"
          f"{'COT':>18s}{'gap %':>7s}")
    for name, s in summary.items():
        print(f"{name:16s}{s['kept']:>6d}{s['iterations']:>9.0f} ({s['iterations'] / ref['iterations']:.2f})"
              f"{s['wall_s']:>9.1f} ({s['wall_s'] / ref['wall_s']:.2f}){s['ms_per_iteration']:>9.1f}"
              f"{s['cot']:>10.6f} ({s['cot'] / ref['cot']:.4f}){100 * s['cot_gap']:>7.2f}")
    out = a.out or str(ROOT / "docs" / "bench" / f"polish-levers-{a.terrain}.json")
    write_json(out, {"terrain": a.terrain, "seeds": a.seeds, "common": common,
                     "variants": variants, "summary": summary, "rows": rows})


if __name__ == "__main__":
    main()
