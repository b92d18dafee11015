"""The runner summary of a sweep: per-terrain counts, the progress-bar postfix, the table.

``pipeline.run`` fills one :class:`TerrainSummary` per terrain from the short dicts its
workers return (``pipeline.run.solve_task``) and prints them with :func:`print_summaries`.
"""
from __future__ import annotations

import dataclasses
import math
import statistics
from pathlib import Path
from typing import Dict, List, Sequence

from pipeline.config import Config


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
