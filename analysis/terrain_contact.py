"""Terrain contact of a stored sweep: swing height, exact-terrain penetration, contact acceleration.

    python -m analysis.terrain_contact --run runs/table2 [--also runs/before ...] [--out <dir>]

Per terrain (and run, when several are given: e.g. the same seeds before and after a
formulation change), from the stored records only:

* ``mid_swing_height`` (m): the swing foot's lowest heel or toe point over the middle half
  of its swing, of the verified solves: how far it clears the ground (0: it skims; records
  written before this metric existed fall back to ``min_swing_height``, over the whole
  swing);
* ``res_terrain_penetration`` (m): the deepest heel, toe or sole point below the exact
  terrain (eq. 17, unsmoothed) between the nodes; verified solves above ``--tolerance``
  (default 2 mm) are counted;
* ``res_contact_acceleration`` (m/s^2) of every IPOPT success, verified or not: the
  distribution the odd-even contact-acceleration mode shows in.

Writes ``terrain_contact.md`` / ``.csv`` and ``terrain_contact.png`` / ``.pdf`` (ECDFs).
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Dict, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from analysis.common import markdown_table, run_parser, terrain_order, verified_mask  # noqa: E402
from pipeline.store import load_records  # noqa: E402

PENETRATION_TOLERANCE = 0.002  # m, the gate issue 13 asks for (verify.penetration)
COLUMNS = {"mid_swing_height": "swing height, middle half of the swing (mm)",
           "res_terrain_penetration": "penetration of the exact terrain (mm)",
           "res_contact_acceleration": "contact acceleration residual (m/s²)"}


def _quantiles(x: pd.Series, scale: float) -> str:
    """``min / median / max`` of ``x`` x ``scale`` (3 significant digits), '–' if empty."""
    x = x.dropna().to_numpy(dtype=float) * scale
    if x.size == 0:
        return "–"
    return " / ".join(f"{v:.3g}" for v in (x.min(), np.median(x), x.max()))


def _with_swing_height(records: pd.DataFrame) -> pd.DataFrame:
    """``mid_swing_height`` filled from ``min_swing_height`` where it was not stored."""
    fallback = records.get("min_swing_height", pd.Series(np.nan, index=records.index))
    mid = records.get("mid_swing_height", pd.Series(np.nan, index=records.index))
    return records.assign(mid_swing_height=mid.fillna(fallback))


def contact_summary(records: pd.DataFrame, run: str = "",
                    tolerance: float = PENETRATION_TOLERANCE) -> pd.DataFrame:
    """One row per terrain: verified count, swing height and penetration of the verified
    solves, contact-acceleration residual of every IPOPT success (min / median / max)."""
    records = _with_swing_height(records)
    ok, success = verified_mask(records), records["success"].fillna(False).astype(bool)
    rows = []
    for terrain in terrain_order(records["terrain"].unique()):
        mine = records["terrain"] == terrain
        ver = records[mine & ok]
        pen = ver.get("res_terrain_penetration", pd.Series(dtype=float))
        rows.append({"run": run, "terrain": terrain,
                     "verified": f"{len(ver)}/{int(mine.sum())}",
                     "swing height mm (min/median/max)": _quantiles(
                         ver["mid_swing_height"], 1e3),
                     "penetration mm (min/median/max)": _quantiles(pen, 1e3),
                     f"verified > {tolerance * 1e3:g} mm": int((pen > tolerance).sum()),
                     "contact acc. m/s² of IPOPT successes (min/median/max)": _quantiles(
                         records.loc[mine & success, "res_contact_acceleration"], 1.0)})
    return pd.DataFrame(rows)


def plot_ecdfs(runs: Dict[str, pd.DataFrame], out_dir: Path, dpi: int = 150) -> Dict[str, Path]:
    """ECDFs of swing height and penetration (verified) and contact acceleration (IPOPT
    successes), one line per (run, terrain)."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    for label, records in runs.items():
        records = _with_swing_height(records)
        ok, success = verified_mask(records), records["success"].fillna(False).astype(bool)
        for terrain in terrain_order(records["terrain"].unique()):
            mine = records["terrain"] == terrain
            name = f"{label} {terrain}".strip()
            for ax, (col, xlabel) in zip(axes, COLUMNS.items()):
                pick = mine & (success if col == "res_contact_acceleration" else ok)
                x = np.sort(records.loc[pick, col].dropna().to_numpy(dtype=float)) \
                    if col in records else np.array([])
                if col != "res_contact_acceleration":
                    x = x * 1e3
                if x.size:
                    ax.step(x, np.arange(1, x.size + 1) / x.size, where="post", label=name)
                ax.set_xlabel(xlabel)
    axes[0].set_ylabel("fraction of solves")
    axes[2].axvline(1.0, color="k", lw=0.8, ls=":")  # verify.contact_acceleration tolerance
    axes[2].set_xscale("log")
    axes[1].axvline(PENETRATION_TOLERANCE * 1e3, color="k", lw=0.8, ls=":")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[2].legend(fontsize=7, loc="lower right")
    paths = {}
    for ext in ("png", "pdf"):
        paths[ext] = out_dir / f"terrain_contact.{ext}"
        fig.savefig(paths[ext], dpi=dpi)
    plt.close(fig)
    return paths


def write_terrain_contact(runs: Dict[str, pd.DataFrame], out_dir: Path,
                          tolerance: float = PENETRATION_TOLERANCE) -> Dict[str, Path]:
    """Table and figure of the records of one run (label "") or several (labelled).

    Returns ``{"md", "csv", "png", "pdf"}`` paths; raises ``ValueError`` if no records."""
    runs = {k: v for k, v in runs.items() if not v.empty}
    if not runs:
        raise ValueError("no stored records")
    out_dir.mkdir(parents=True, exist_ok=True)
    table = pd.concat([contact_summary(r, k, tolerance) for k, r in runs.items()],
                      ignore_index=True)
    if list(runs) == [""]:
        table = table.drop(columns="run")
    files = {"md": out_dir / "terrain_contact.md", "csv": out_dir / "terrain_contact.csv"}
    files["md"].write_text("# Terrain contact\n\n" + markdown_table(table) + "\n",
                           encoding="utf-8")
    table.to_csv(files["csv"], index=False)
    files.update(plot_ecdfs(runs, out_dir))
    return files


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = run_parser(__doc__, "analysis", raw=True, seeds=False)
    ap.add_argument("--also", type=Path, action="append", default=[], metavar="RUN",
                    help="another run to compare (e.g. the same seeds before a change)")
    ap.add_argument("--tolerance", type=float, default=PENETRATION_TOLERANCE,
                    help="penetration counted above this (m, default 0.002)")
    args = ap.parse_args(argv)
    dirs = [args.run, *args.also]
    runs = {(d.name if len(dirs) > 1 else ""): load_records(d) for d in dirs}
    try:
        files = write_terrain_contact(runs, args.out or args.run / "analysis", args.tolerance)
    except ValueError as exc:
        print(f"error: {exc} under {', '.join(map(str, dirs))}", file=sys.stderr)
        return 2
    print(files["md"].read_text(encoding="utf-8"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
