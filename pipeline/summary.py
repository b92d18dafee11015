"""The runner summary of a sweep: per-terrain counts, the progress-bar postfix, the table.

``pipeline.run`` fills one :class:`TerrainSummary` per terrain from the short dicts its
workers return (``pipeline.run.solve_task``) and prints them with :func:`print_summaries`;
:func:`study_lines` adds what the run folder holds over every run of the sweep so far (a
study resumed across days), with the time it took and an estimate of what is left.
"""
from __future__ import annotations

import dataclasses
import math
import statistics
from pathlib import Path
from typing import Dict, List, Sequence

import numpy as np
import pandas as pd

from pipeline.config import Config
from pipeline.store.best import verified_mask


@dataclasses.dataclass
class TerrainSummary:
    """The counts of one terrain's sweep, for the progress bar and the runner summary."""

    terrain: str
    done: int = 0
    verified: int = 0
    best_cot: float = math.inf
    walls: List[float] = dataclasses.field(default_factory=list)
    builds: List[float] = dataclasses.field(default_factory=list)
    wall_total: float = 0.0
    skipped: int = 0
    crashed: int = 0

    def add(self, out: Dict) -> None:
        """Count one finished solve (the summary returned by :func:`solve_task`)."""
        self.done += 1
        self.verified += bool(out["verified"])
        self.walls.append(out["wall_s"])
        if out["build_s"]:
            self.builds.append(out["build_s"])
        if out["verified"] and out["cot"] < self.best_cot:
            self.best_cot = out["cot"]

    def postfix(self) -> str:
        best = f"{self.best_cot:.4f}" if math.isfinite(self.best_cot) else "-"
        return f"verified {self.verified}/{self.done}, best COT {best}"

    def line(self) -> str:
        med = statistics.median(self.walls) if self.walls else math.nan
        best = f"{self.best_cot:.4f}" if math.isfinite(self.best_cot) else "-"
        return (f"{self.terrain:16s} solved {self.done:4d}  verified {self.verified:4d}  "
                f"best COT {best:>7s}  median solve {med:6.1f} s  wall {self.wall_total:7.0f} s"
                f"  (skipped {self.skipped}, crashed/timeout {self.crashed})")


def print_summaries(cfg: Config, run_dir: Path, summaries: List[TerrainSummary]) -> None:
    """The runner summary: one line per terrain and, for several, the total."""
    print(f"\nsweep {cfg.sweep.name!r} in {run_dir}:")
    for s in summaries:
        print("  " + s.line())
    if len(summaries) > 1:
        done = sum(s.done for s in summaries)
        wall = sum(s.wall_total for s in summaries)
        print(f"  {'total':16s} solved {done:4d}  verified {sum(s.verified for s in summaries):4d}"
              f"  wall {wall:7.0f} s = {wall / 3600:.2f} h for {len(summaries)} terrains")


def seed_blocks(seeds: int, block: int) -> List[int]:
    """The seed counts to run up to, in order: ``[seeds]``, or every ``block`` up to ``seeds``.

    >>> seed_blocks(200, 0), seed_blocks(50, 20)
    ([200], [20, 40, 50])
    """
    return [seeds] if block <= 0 else [*range(block, seeds, block), seeds]


def merge_summaries(parts: Sequence[TerrainSummary], seeds: int) -> List[TerrainSummary]:
    """One summary per terrain (first-seen order) from the summaries of its seed blocks.

    ``skipped`` becomes the seeds below ``seeds`` that this sweep did not solve: a later
    block's own count would also hold the seeds an earlier block of the same sweep solved.
    """
    out: Dict[str, TerrainSummary] = {}
    for p in parts:
        m = out.setdefault(p.terrain, TerrainSummary(p.terrain))
        m.done += p.done
        m.verified += p.verified
        m.best_cot = min(m.best_cot, p.best_cot)
        m.walls += p.walls
        m.builds += p.builds
        m.wall_total += p.wall_total
        m.crashed += p.crashed
    for m in out.values():
        m.skipped = seeds - m.done
    return list(out.values())


def busy_seconds(started: pd.Series, finished: pd.Series) -> float:
    """Length of the union of the intervals [started, finished], s: the time in which at
    least one worker was solving (ISO 8601 times; rows without both are left out)."""
    start = pd.to_datetime(started, errors="coerce", utc=True)
    end = pd.to_datetime(finished, errors="coerce", utc=True)
    keep = start.notna() & end.notna()
    spans = sorted(zip(start[keep], end[keep]))
    total, lo, hi = 0.0, None, None
    for a, b in spans:
        if hi is None or a > hi:  # a gap: close the previous stretch
            total += (hi - lo).total_seconds() if hi is not None else 0.0
            lo, hi = a, b
        else:
            hi = max(hi, b)
    return total + ((hi - lo).total_seconds() if hi is not None else 0.0)


def study_lines(records: pd.DataFrame, terrains: Sequence[str], seeds: int) -> List[str]:
    """What the run folder holds of seeds ``0..seeds-1`` per terrain, over every run so far.

    Per terrain: stored / planned, verified, best COT, median solve, summed solve time (and
    how many polishes the stage cache served, where it served any). The
    total adds the time the workers were busy (:func:`busy_seconds`; between runs the
    study is not counted) and the time still to go: each terrain's missing seeds at its
    median solve (all terrains' median where it has none), divided by the parallelism the
    records show (solve time / busy time).
    """
    rec = records[records["terrain"].isin(terrains) & (records["seed"] < seeds)]
    wall = pd.to_numeric(rec.get("wall_s"), errors="coerce").fillna(0.0)
    verified = verified_mask(rec)
    overall = float(wall.median()) if len(rec) else math.nan
    source = rec.get("polish_source", pd.Series("", index=rec.index)).fillna("")
    lines, todo_s = [], 0.0
    for t in terrains:
        mine = rec["terrain"] == t
        ok, walls, n = rec[mine & verified], wall[mine], int(mine.sum())
        med = float(walls.median()) if n else overall
        todo_s += (seeds - n) * med
        best = f"{ok['cot'].min():.4f}" if len(ok) else "-"
        shown = f"{med:6.1f}" if n else f"{'-':>6s}"
        served = int((source[mine] != "").sum())
        lines.append(f"{t:16s} stored {n:4d}/{seeds:<4d} verified {len(ok):4d}  "
                     f"best COT {best:>7s}  median solve {shown} s  "
                     f"solve time {walls.sum() / 3600:6.2f} h"
                     + (f"  polish served {served}" if served else ""))
    busy = busy_seconds(rec.get("started_at", pd.Series(dtype=str)),
                        rec.get("finished_at", pd.Series(dtype=str)))
    pace = wall.sum() / busy if busy > 0 else 1.0
    left = len(terrains) * seeds - len(rec)
    eta = f"{todo_s / pace / 3600:.1f} h" if np.isfinite(todo_s) else "unknown"
    lines.append(f"{'total':16s} stored {len(rec):4d}/{len(terrains) * seeds:<4d} verified "
                 f"{int(verified.sum()):4d}  solve time {wall.sum() / 3600:.2f} h, "
                 f"workers busy {busy / 3600:.2f} h (x{pace:.1f}); {left} to go: "
                 f"about {eta} at this pace")
    return lines


def print_study(run_dir: Path, records: pd.DataFrame, terrains: Sequence[str],
                seeds: int) -> None:
    """Print :func:`study_lines` under the runner summary."""
    print(f"stored in {run_dir} over every run of this sweep:")
    for line in study_lines(records, terrains, seeds):
        print("  " + line)
