"""The later stages' results of a run, shared by its workers through the run folder.

A later stage (the polish) is a deterministic map from the previous stage's solution to
its own: random guesses that reach the same first-stage solution would polish it again.
:class:`StageCache` keeps each computed later stage under the solution it started from::

    run_dir/stage_cache/terrain=<terrain>/<stage>-<seed>.key.npy   the start (NLP vector)
    run_dir/stage_cache/terrain=<terrain>/<stage>-<seed>.pkl       (seed, result, solution)

and serves it to a solve whose start is within ``tol`` of a kept one (the largest absolute
difference of the scaled NLP vectors, whose entries are O(1)). The value is written before
its key, each atomically: a key always has its value, and a kill leaves at most an ignored
dot-file. Workers on other machines share the cache through the run folder as they share
the records (dask, Slurm). Two workers may compute the same entry at once; both are kept
and either serves.
"""
from __future__ import annotations

import io
import os
import pickle
from pathlib import Path
from typing import Any, Dict, Optional, Tuple

import numpy as np

from pipeline.store.atomic import write_bytes
from pipeline.store.layout import terrain_dir

STAGE_CACHE = "stage_cache"


class StageCache:
    """Later-stage results of one terrain of a run folder (see the module docstring)."""

    def __init__(self, run_dir: os.PathLike | str, terrain: str, tol: float):
        self.dir = terrain_dir(Path(run_dir) / STAGE_CACHE, terrain)
        self.tol = float(tol)
        self._keys: Dict[Path, Tuple[int, np.ndarray]] = {}  # key file -> (stage, start)

    def get(self, index: int, x: np.ndarray) -> Optional[Tuple[int, Any, Any]]:
        """(seed, result, solution) of stage ``index`` from a start within ``tol`` of ``x``,
        the closest one; None if there is none."""
        best, gap = None, self.tol
        for path, (stage, start) in self._entries().items():
            if stage == index and start.shape == x.shape:
                d = float(np.max(np.abs(start - x))) if x.size else 0.0
                if d <= gap:
                    best, gap = path, d
        if best is None:
            return None
        with open(_value_path(best), "rb") as fh:
            return pickle.load(fh)

    def put(self, index: int, x: np.ndarray, seed: int, result: Any, solution: Any) -> None:
        """Keep stage ``index``'s ``result`` and IPOPT ``solution`` of ``seed``, started
        from ``x``."""
        key = self.dir / f"{index}-{seed}.key.npy"
        write_bytes(pickle.dumps((seed, result, solution), protocol=pickle.HIGHEST_PROTOCOL),
                    _value_path(key))
        buf = io.BytesIO()
        np.save(buf, np.asarray(x, dtype=float))
        write_bytes(buf.getvalue(), key)
        self._keys[key] = (index, np.asarray(x, dtype=float))

    def _entries(self) -> Dict[Path, Tuple[int, np.ndarray]]:
        """Every key in the folder, those of other workers read once."""
        if self.dir.is_dir():
            for path in sorted(self.dir.glob("[!.]*.key.npy")):
                if path not in self._keys:
                    self._keys[path] = (int(path.name.split("-")[0]), np.load(path))
        return self._keys


def _value_path(key: Path) -> Path:
    return key.with_name(key.name[: -len(".key.npy")] + ".pkl")
