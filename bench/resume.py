"""Resume cost: what a rerun of a stored sweep spends before its first new solve.

    python bench/resume.py RUN [Hydra overrides of that run, e.g. experiment=table2]

On a run folder whose seeds are all stored (``sweep.seeds`` = the seeds it holds per
terrain), times ``pipeline.run.run`` skipping every block, and, in the same process, the
record scan each block makes: the whole run's records (before stop 32) against one
terrain's folder (now). Prints a table; writes docs/bench/resume.json.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import sys
import time
import timeit
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchjson import write_json  # noqa: E402


def _best_of(fn) -> float:
    """The fastest of 3 calls, s (the least disturbed by other load)."""
    return min(timeit.repeat(fn, number=1, repeat=3))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--out", default=str(ROOT / "docs" / "bench" / "resume.json"))
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args(argv)
    from pipeline import store
    from pipeline.compose import compose
    from pipeline.run import run
    from pipeline.summary import seed_blocks

    recs = store.load_records(args.run)
    per_terrain = recs.groupby("terrain")["seed"].count()
    seeds = int(per_terrain.min())
    cfg = compose([*args.overrides, f"sweep.name={args.run.name}",
                   f"paths.runs={args.run.parent}", f"sweep.seeds={seeds}"])
    terrains = list(cfg.sweep.terrains) or [cfg.terrain.name]
    blocks = len(seed_blocks(seeds, cfg.sweep.seed_block)) * len(terrains)
    whole = _best_of(lambda: store.scan(args.run))
    one = _best_of(lambda: [store.scan(args.run, t) for t in terrains]) / len(terrains)
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        summaries = run(cfg, progress=False)
    skip = time.perf_counter() - t0
    assert sum(s.done for s in summaries) == 0, "the folder was not complete: seeds were solved"
    out = {"run": str(args.run), "records": int(len(recs)), "terrains": len(terrains),
           "seeds_per_terrain": seeds, "blocks": blocks, "scan_whole_run_s": whole,
           "scan_one_terrain_s": one, "scans_per_resume_before_s": blocks * whole,
           "scans_per_resume_now_s": blocks * one, "resume_wall_now_s": skip}
    print(f"{'records':>8} {'blocks':>7} {'scan run s':>11} {'scan terrain s':>15} "
          f"{'scans before s':>15} {'scans now s':>12} {'resume now s':>13}")
    print(f"{out['records']:8d} {blocks:7d} {whole:11.2f} {one:15.2f} "
          f"{blocks * whole:15.1f} {blocks * one:12.1f} {skip:13.1f}")
    write_json(args.out, out)


if __name__ == "__main__":
    main()
