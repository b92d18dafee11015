"""Distinct local optima: which verified solves of a sweep found the same gait.

    python -m analysis.optima --run runs/table2 --out runs/table2/analysis

IPOPT returns a local optimum; from random initial guesses many seeds reach the same one.
Two verified solves of a terrain are taken to be the **same gait** when their cost of
transport (COT) agrees within a relative tolerance and their step length and step time
within absolute tolerances (defaults: 1 %, 5 mm and 5 ms). Solves are grouped greedily in
order of increasing COT (ties: lowest seed): a solve joins the first gait whose *best*
solve (its lowest-COT member, which founded it) it matches, or founds a new gait. Every
member of a gait therefore lies within the tolerances of the gait's best solve, the best
solves of two different gaits never match each other, and gait 1 is the best gait of the
terrain. The grouping is deterministic and does not depend on the other terrains.

``optima.md``: per terrain the number of distinct gaits, and per gait its COT, step length,
step time, speed and how many seeds found it (count, fraction of all seeds of the terrain
and fraction of its verified seeds). ``optima.csv``: the gait table at full precision.

Only stored records are read (``pipeline.store.load_records``); nothing is re-solved.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import pandas as pd

from analysis import active
from analysis.common import (load_run, markdown_table, run_parser, terrain_label,
                             terrain_order, verified_mask)

#: Default relative COT tolerance of one gait (1 %).
COT_RTOL = 0.01
#: Default absolute step-length tolerance of one gait (m).
STEP_LENGTH_ATOL = 0.005
#: Default absolute step-time tolerance of one gait (s).
STEP_TIME_ATOL = 0.005

#: Columns of :func:`distinct_gaits`.
GAIT_COLUMNS = ("terrain", "label", "gait", "cot", "cot_max", "step_length_m", "step_time_s",
                "speed_mps", "best_seed", "n_seeds", "frac_seeds", "frac_verified", "seeds",
                "stage1_origins", "bounds_vs_best", "n_solves", "n_verified")


def _check_tolerances(cot_rtol: float, step_length_atol: float, step_time_atol: float) -> None:
    for name, v in (("cot_rtol", cot_rtol), ("step_length_atol", step_length_atol),
                    ("step_time_atol", step_time_atol)):
        if not np.isfinite(v) or v < 0:
            raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")


def _numeric(records: pd.DataFrame, column: str) -> np.ndarray:
    if column not in records:
        return np.full(len(records), np.nan)
    return pd.to_numeric(records[column], errors="coerce").to_numpy(dtype=float)


def assign_gaits(records: pd.DataFrame, cot_rtol: float = COT_RTOL,
                 step_length_atol: float = STEP_LENGTH_ATOL,
                 step_time_atol: float = STEP_TIME_ATOL) -> pd.Series:
    """Gait number of every verified solve, within its terrain.

    Parameters
    ----------
    records : pandas.DataFrame
        One row per solve (``pipeline.store.load_records``), any number of terrains.
    cot_rtol : float
        Relative COT tolerance (dimensionless): a solve matches a gait whose best solve has
        COT c when ``|cot - c| <= cot_rtol * |c|``. Default 0.01 (1 %).
    step_length_atol : float
        Absolute step-length tolerance (m). Default 0.005 (5 mm).
    step_time_atol : float
        Absolute step-time tolerance (s). Default 0.005 (5 ms).

    Returns
    -------
    pandas.Series
        Nullable integer (``Int64``) aligned with ``records.index``: 1, 2, ... per terrain
        in increasing COT of each gait's best solve; ``<NA>`` for solves that are not
        verified (see :func:`analysis.common.verified_mask`). A verified solve with a
        missing step length or step time matches nothing and forms a gait of its own.

    Raises
    ------
    ValueError
        If a tolerance is negative or not finite.
    """
    _check_tolerances(cot_rtol, step_length_atol, step_time_atol)
    labels = pd.Series(pd.NA, index=records.index, dtype="Int64")
    if records.empty or "terrain" not in records:
        return labels
    ok = verified_mask(records)
    solved = records[ok]
    values = np.column_stack([_numeric(solved, "cot"), _numeric(solved, "step_length"),
                              _numeric(solved, "step_time")])
    seeds = _numeric(solved, "seed")
    terrains = solved["terrain"].astype(str).to_numpy()
    out = np.zeros(len(solved), dtype=np.int64)
    for terrain in np.unique(terrains):
        rows = np.flatnonzero(terrains == terrain)
        rows = rows[np.lexsort((seeds[rows], values[rows, 0]))]  # by COT, then seed
        leaders: List[np.ndarray] = []  # (cot, step length, step time) of each gait's best
        for i in rows:
            c, L, T = values[i]
            for g, (c0, L0, T0) in enumerate(leaders):
                if (abs(c - c0) <= cot_rtol * abs(c0) and abs(L - L0) <= step_length_atol
                        and abs(T - T0) <= step_time_atol):  # False for any NaN
                    out[i] = g + 1
                    break
            else:
                leaders.append(values[i])
                out[i] = len(leaders)
    labels.loc[solved.index] = out
    return labels


def stage1_origins(stage1_cot, rtol: float = COT_RTOL) -> List[Tuple[float, int]]:
    """The stage-1 gaits that a gait's solves were polished from.

    Stage-1 COTs are grouped greedily in increasing order: a value joins the first group
    whose lowest value it is within ``rtol`` of (relative), else founds a group.

    Parameters
    ----------
    stage1_cot : array-like of float
        Stage-1 COT (-) of the gait's solves; NaN (no stage 1 stored) is skipped.
    rtol : float
        Relative tolerance of one stage-1 gait (dimensionless).

    Returns
    -------
    list of (float, int)
        (lowest stage-1 COT of the group, number of solves), most solves first, then by COT.
    """
    values = np.sort(np.asarray(stage1_cot, dtype=float))
    groups: List[List[float]] = []
    for v in values[np.isfinite(values)]:
        for g in groups:
            if abs(v - g[0]) <= rtol * abs(g[0]):
                g.append(v)
                break
        else:
            groups.append([v])
    return sorted(((g[0], len(g)) for g in groups), key=lambda x: (-x[1], x[0]))


def origins_text(origins: List[Tuple[float, int]]) -> str:
    """``"0.127 (6), 0.202 (2)"``: :func:`stage1_origins` as text; ``"–"`` if empty."""
    return ", ".join(f"{c:.3g} ({n})" for c, n in origins) or "–"


def distinct_gaits(records: pd.DataFrame, cot_rtol: float = COT_RTOL,
                   step_length_atol: float = STEP_LENGTH_ATOL,
                   step_time_atol: float = STEP_TIME_ATOL) -> pd.DataFrame:
    """The distinct gaits (local optima) per terrain, with how many seeds found each.

    Parameters
    ----------
    records : pandas.DataFrame
        One row per solve (``pipeline.store.load_records``).
    cot_rtol, step_length_atol, step_time_atol : float
        Tolerances of one gait (dimensionless, m, s); see :func:`assign_gaits`.

    Returns
    -------
    pandas.DataFrame
        One row per (terrain, gait), terrains in Table II order, gaits by number. Columns:

        * ``terrain``, ``label``; ``gait`` (1 = the terrain's best gait);
        * the gait's best solve (lowest COT, then lowest seed): ``cot`` (-),
          ``step_length_m`` (m), ``step_time_s`` (s), ``speed_mps`` (m/s), ``best_seed``;
          ``cot_max``: the highest COT among its solves (-);
        * ``n_seeds``: how many seeds found it, ``frac_seeds`` = n_seeds / n_solves,
          ``frac_verified`` = n_seeds / n_verified, ``seeds`` (comma-separated text);
        * ``stage1_origins``: the stage-1 gaits its solves were polished from, as text
          (:func:`stage1_origins`, :func:`origins_text`; same COT tolerance);
        * ``bounds_vs_best``: the bounds active in most of its solves and not in most of
          gait 1's (``+``), and the other way round (``-``); :func:`analysis.active.difference`;
        * ``n_solves`` (all stored solves of the terrain, any status), ``n_verified``.

        A terrain without a verified solve has no row (see :func:`gait_counts`).
        ``attrs["tolerances"]`` holds the three tolerances.
    """
    labels = assign_gaits(records, cot_rtol, step_length_atol, step_time_atol)
    rows: List[Dict[str, object]] = []
    if not records.empty:
        for terrain in terrain_order(records["terrain"]):
            sel = (records["terrain"] == terrain).to_numpy()
            rec = records[sel].assign(_gait=labels[sel])
            n_all = len(rec)
            ok = rec[rec["_gait"].notna()]
            best_bounds = active.majority(ok[ok["_gait"] == 1])  # once per terrain
            for g, grp in ok.groupby("_gait", sort=True):
                grp = grp.sort_values(["cot", "seed"], kind="stable")
                best = grp.iloc[0]
                rows.append({
                    "terrain": terrain, "label": terrain_label(terrain), "gait": int(g),
                    "cot": float(best["cot"]), "cot_max": float(grp["cot"].max()),
                    "step_length_m": float(best.get("step_length", np.nan)),
                    "step_time_s": float(best.get("step_time", np.nan)),
                    "speed_mps": float(best.get("speed", np.nan)),
                    "best_seed": int(best["seed"]), "n_seeds": len(grp),
                    "frac_seeds": len(grp) / n_all, "frac_verified": len(grp) / len(ok),
                    "seeds": ",".join(str(int(s)) for s in sorted(grp["seed"])),
                    "stage1_origins": origins_text(stage1_origins(
                        _numeric(grp, "stage1_cot"), cot_rtol)),
                    "bounds_vs_best": active.label_difference(active.majority(grp),
                                                              best_bounds),
                    "n_solves": n_all, "n_verified": len(ok),
                })
    df = pd.DataFrame(rows, columns=list(GAIT_COLUMNS))
    for c in ("gait", "best_seed", "n_seeds", "n_solves", "n_verified"):
        df[c] = df[c].astype("int64")
    df.attrs["tolerances"] = {"cot_rtol": float(cot_rtol),
                              "step_length_atol": float(step_length_atol),
                              "step_time_atol": float(step_time_atol)}
    return df


def gait_counts(records: pd.DataFrame, cot_rtol: float = COT_RTOL,
                step_length_atol: float = STEP_LENGTH_ATOL,
                step_time_atol: float = STEP_TIME_ATOL) -> pd.DataFrame:
    """Number of distinct gaits per terrain.

    Parameters
    ----------
    records : pandas.DataFrame
        One row per solve (``pipeline.store.load_records``).
    cot_rtol, step_length_atol, step_time_atol : float
        Tolerances of one gait (dimensionless, m, s); see :func:`assign_gaits`.

    Returns
    -------
    pandas.DataFrame
        One row per terrain present in ``records`` (Table II order): ``terrain``,
        ``n_solves``, ``n_verified``, ``n_distinct_gaits`` (0 without a verified solve),
        ``frac_best_gait`` (fraction of all seeds that found gait 1; NaN without one),
        ``n_single_seed_gaits`` (gaits found by one seed only) and ``p_new_gait``, the
        Good-Turing estimate n_single_seed_gaits / n_verified of the probability that one
        more verified seed finds a gait not seen yet (NaN without a verified solve): how far
        the terrain's seeds are from having found every gait a random guess reaches.
    """
    labels = assign_gaits(records, cot_rtol, step_length_atol, step_time_atol)
    rows = []
    if not records.empty:
        for terrain in terrain_order(records["terrain"]):
            lab = labels[(records["terrain"] == terrain).to_numpy()]
            n_gaits = int(lab.nunique(dropna=True))
            n_ok = int(lab.notna().sum())
            singles = int((lab.value_counts(dropna=True) == 1).sum())
            rows.append({"terrain": terrain, "n_solves": len(lab),
                         "n_verified": n_ok, "n_distinct_gaits": n_gaits,
                         "frac_best_gait": (float((lab == 1).sum()) / len(lab)) if n_gaits
                         else np.nan,
                         "n_single_seed_gaits": singles,
                         "p_new_gait": singles / n_ok if n_ok else np.nan})
    return pd.DataFrame(rows, columns=["terrain", "n_solves", "n_verified", "n_distinct_gaits",
                                       "frac_best_gait", "n_single_seed_gaits", "p_new_gait"])


# --------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------
def tolerance_text(tolerances: Optional[Dict[str, float]] = None) -> str:
    """One sentence stating when two solves count as the same gait."""
    tol = {"cot_rtol": COT_RTOL, "step_length_atol": STEP_LENGTH_ATOL,
           "step_time_atol": STEP_TIME_ATOL, **(tolerances or {})}
    return (f"Two verified solves are the same gait when their COT agrees within "
            f"{tol['cot_rtol'] * 100:.3g} % and their step length and step time within "
            f"{tol['step_length_atol'] * 1e3:.3g} mm and {tol['step_time_atol'] * 1e3:.3g} ms "
            f"of the gait's best solve (grouped in order of increasing COT).")


def to_markdown(gaits: pd.DataFrame, counts: pd.DataFrame) -> str:
    """Markdown of :func:`gait_counts` and :func:`distinct_gaits` with a note on the grouping.

    Parameters
    ----------
    gaits : pandas.DataFrame
        Output of :func:`distinct_gaits`.
    counts : pandas.DataFrame
        Output of :func:`gait_counts` (same records and tolerances).

    Returns
    -------
    str
    """
    summary = pd.DataFrame({
        "terrain": counts["terrain"],
        "verified": [f"{v}/{n}" for v, n in zip(counts["n_verified"], counts["n_solves"],
                                                strict=True)],
        "distinct gaits": counts["n_distinct_gaits"],
        "seeds finding the best gait": ["–" if not np.isfinite(f) else f"{f:.2f}"
                                        for f in counts["frac_best_gait"]],
        "gaits of one seed": counts["n_single_seed_gaits"],
        "P(new gait), next seed": ["–" if not np.isfinite(p) else f"{p:.3f}"
                                   for p in counts["p_new_gait"]],
    })
    detail = pd.DataFrame({
        "terrain": gaits["terrain"], "gait": gaits["gait"],
        "COT": [f"{c:.4f}" for c in gaits["cot"]],
        "COT max": [f"{c:.4f}" for c in gaits["cot_max"]],
        "step length m": [f"{v:.3f}" for v in gaits["step_length_m"]],
        "step time s": [f"{v:.3f}" for v in gaits["step_time_s"]],
        "speed m/s": [f"{v:.2f}" for v in gaits["speed_mps"]],
        "seeds": [f"{n} ({f:.2f} of all, {fv:.2f} of verified)" for n, f, fv in
                  zip(gaits["n_seeds"], gaits["frac_seeds"], gaits["frac_verified"],
                      strict=True)],
        "best seed": gaits["best_seed"],
        "from stage-1 COT (seeds)": gaits["stage1_origins"],
    })
    note = (tolerance_text(gaits.attrs.get("tolerances"))
            + " P(new gait) is the Good-Turing estimate (gaits found by one seed) / (verified "
              "seeds) of the chance that one more verified seed finds an unseen gait."
              " COT, step length, step time and speed are those of the gait's best solve; "
              "COT max is the highest COT among its solves; \"from stage-1 COT\" lists the "
              "stage-1 gaits (same COT tolerance) its solves were polished from. Fractions are of all stored "
              "solves (seeds) of the terrain and of its verified solves.")
    return ("# Distinct local optima per terrain\n\n" + markdown_table(summary) + "\n\n"
            + (markdown_table(detail) if len(detail) else "No verified solve.") + "\n\n"
            + note + "\n" + _bounds_text(gaits))


def _bounds_text(gaits: pd.DataFrame) -> str:
    # one line per gait after the first: what bounds it that does not bound gait 1
    lines = [f"* {r.terrain} gait {r.gait} (COT {r.cot:.4f}): `{r.bounds_vs_best}`"
             for r in gaits.itertuples() if r.gait > 1]
    if not lines:
        return ""
    return ("\n**Active bounds against the terrain's best gait** (`+`: active in most of the "
            "gait's solves and not in most of gait 1's; `-`: the other way round; `=`: the "
            "same; labels: `pipeline/active.py`):\n\n" + "\n".join(lines) + "\n")


def write_optima(gaits: pd.DataFrame, counts: pd.DataFrame, out_dir) -> Dict[str, Path]:
    """Write ``optima.md`` and ``optima.csv`` (the gait table, full precision).

    Parameters
    ----------
    gaits : pandas.DataFrame
        Output of :func:`distinct_gaits`.
    counts : pandas.DataFrame
        Output of :func:`gait_counts`.
    out_dir : path-like
        Created if needed.

    Returns
    -------
    dict of str to pathlib.Path
        ``{"md": ..., "csv": ...}``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"md": out / "optima.md", "csv": out / "optima.csv"}
    paths["md"].write_text(to_markdown(gaits, counts), encoding="utf-8")
    gaits.to_csv(paths["csv"], index=False)
    return paths


def add_tolerance_arguments(ap: argparse.ArgumentParser) -> None:
    """Add ``--cot-rtol``, ``--step-length-atol`` (m) and ``--step-time-atol`` (s) to a CLI."""
    ap.add_argument("--cot-rtol", type=float, default=COT_RTOL,
                    help=f"relative COT tolerance of one gait (default {COT_RTOL:g})")
    ap.add_argument("--step-length-atol", type=float, default=STEP_LENGTH_ATOL,
                    help=f"step-length tolerance of one gait, m (default {STEP_LENGTH_ATOL:g})")
    ap.add_argument("--step-time-atol", type=float, default=STEP_TIME_ATOL,
                    help=f"step-time tolerance of one gait, s (default {STEP_TIME_ATOL:g})")


def tolerance_kwargs(args: argparse.Namespace) -> Dict[str, float]:
    """The keyword arguments of :func:`assign_gaits` from :func:`add_tolerance_arguments`."""
    return {"cot_rtol": args.cot_rtol, "step_length_atol": args.step_length_atol,
            "step_time_atol": args.step_time_atol}


def main(argv: Optional[Sequence[str]] = None) -> int:
    """CLI: ``python -m analysis.optima --run runs/<sweep> --out <dir>``."""
    ap = run_parser(__doc__, "analysis")
    add_tolerance_arguments(ap)
    args = ap.parse_args(argv)
    records = load_run(args.run, args.seeds)
    if records is None:
        return 2
    try:
        gaits = distinct_gaits(records, **tolerance_kwargs(args))
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    counts = gait_counts(records, **tolerance_kwargs(args))
    paths = write_optima(gaits, counts, args.out or args.run / "analysis")
    print(to_markdown(gaits, counts))
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
