"""Statistics of the sensitivity attribution (:mod:`analysis.sensitivity`): metrics per
terrain x variant, distances between COT distributions, the ladder and the Morris indices.

Verified solves only in every COT distribution; rejected solves (IPOPT success, failed
verification) are counted apart. Reads record frames only; nothing is re-solved.
"""
from __future__ import annotations

import math
import re
import warnings
from typing import Dict

import numpy as np
import pandas as pd
import yaml
from scipy import stats

from analysis.common import terrain_order, verified_mask
from analysis.optima import COT_RTOL, gait_counts

REFERENCE = "default"  #: the variant every distance is measured to
COT_LOW = 0.2  #: the paper's Fig. 6 threshold ("more than 100 ... lower than 0.2")
BOOTSTRAP = 999  #: resamples of the Wasserstein-1 interval
LADDER = re.compile(r"^ladder_(\d+)_(.+)$")
MORRIS = re.compile(r"^morris_(\d+)_(\d+)$")


def family(variant: str) -> str:
    """``ladder``, ``morris`` or ``factor``, from the variant's name."""
    return "ladder" if LADDER.match(variant) else "morris" if MORRIS.match(variant) else "factor"


def _cot(sel: pd.DataFrame) -> np.ndarray:
    return pd.to_numeric(sel.loc[verified_mask(sel), "cot"], errors="coerce").to_numpy(float)


def distances(cot: np.ndarray, ref: np.ndarray, seed: int = 0) -> Dict[str, float]:
    """Distances of one COT sample to the reference sample (both verified solves only).

    Returns ``w1`` (Wasserstein-1, COT units; ``w1_rel`` per median reference COT) with a
    95 % percentile bootstrap interval ``w1_lo, w1_hi``, the KS statistic ``ks`` and p-value
    ``ks_p``, and the k-sample Anderson-Darling p-value ``ad_p`` (scipy caps it to [0.001,
    0.25]). KS and AD compare the COTs on a logarithmic grid of the gait tolerance
    (:data:`analysis.optima.COT_RTOL`, 1 %): two seeds that reach the same gait to within
    solver precision are equal there, not a significant difference. NaN where a sample has
    fewer than two solves (or, for AD, a single distinct value in both).
    """
    out = dict.fromkeys(("w1", "w1_rel", "w1_lo", "w1_hi", "ks", "ks_p", "ad_p"), math.nan)
    if len(cot) < 2 or len(ref) < 2:
        return out
    out["w1"] = float(stats.wasserstein_distance(cot, ref))
    out["w1_rel"] = out["w1"] / float(np.median(ref))
    boot = stats.bootstrap((cot, ref), stats.wasserstein_distance, n_resamples=BOOTSTRAP,
                           vectorized=False, method="percentile", rng=seed)
    out["w1_lo"], out["w1_hi"] = (float(v) for v in boot.confidence_interval)
    cot, ref = _grid(cot), _grid(ref)
    ks = stats.ks_2samp(cot, ref)
    out["ks"], out["ks_p"] = float(ks.statistic), float(ks.pvalue)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the capped p-value warns
        try:
            out["ad_p"] = float(stats.anderson_ksamp([cot, ref]).pvalue)
        except ValueError:  # all values identical
            pass
    return out


def _grid(cot: np.ndarray) -> np.ndarray:
    """COT on a logarithmic grid of relative width ``COT_RTOL`` (integers)."""
    return np.round(np.log(cot) / math.log1p(COT_RTOL))


def _rejected_by(rejected: pd.DataFrame) -> str:
    """The residual families that rejected IPOPT successes, most frequent first (``family n``)."""
    if rejected.empty or "failed_checks" not in rejected:
        return ""
    fams = pd.Series([f for text in rejected["failed_checks"].fillna("") for f in
                      str(text).split(",") if f])
    return ", ".join(f"{k} {v}" for k, v in fams.value_counts().head(2).items())


def _rejected(sel: pd.DataFrame) -> pd.DataFrame:
    """IPOPT successes that our verification rejected."""
    ok = verified_mask(sel)
    success = sel["success"].fillna(False).astype(bool) if "success" in sel else ok
    return sel[success & ~ok]


def rejected_cot(rejected: pd.DataFrame) -> np.ndarray:
    """COT integrated on the interpolants of rejected solves, sorted (the objective's COT
    where a record lacks it)."""
    col = "cot_integrated" if "cot_integrated" in rejected else "cot"
    cot = pd.to_numeric(rejected.get(col, pd.Series(dtype=float)), errors="coerce").dropna()
    return np.sort(cot.to_numpy(float))


def variant_metrics(sel: pd.DataFrame) -> Dict[str, float]:
    """The metrics of one terrain x variant (a dict, one entry per column).

    ``seeds`` stored solves, ``verified`` and ``verified_rate``, ``rejected`` (IPOPT success,
    verification failed) and ``rejected_by`` (the families that failed, with counts),
    ``gaits`` (distinct verified gaits, :func:`analysis.optima.gait_counts`) and ``basin`` (share of all seeds reaching the best gait), ``best_cot``, ``median_cot``,
    ``frac_low`` (share of verified solves with COT < 0.2), ``spread`` (IQR / median of the
    verified COT), ``rejected_median_cot`` (median COT *integrated on the interpolants* of the
    rejected solves: never mixed into the verified statistics), ``median_iterations`` and
    ``median_wall_s`` over all solves.
    """
    ok = verified_mask(sel)
    cot, rejected = _cot(sel), _rejected(sel)
    rej_cot = rejected_cot(rejected)
    counts = gait_counts(sel).iloc[0] if len(sel) else None
    q1, med, q3 = (np.percentile(cot, [25, 50, 75]) if len(cot) else (math.nan,) * 3)
    return {"seeds": len(sel), "verified": int(ok.sum()), "verified_rate": float(ok.mean()),
            "rejected": len(rejected), "rejected_by": _rejected_by(rejected),
            "gaits": int(counts["n_distinct_gaits"]) if counts is not None else 0,
            "basin": float(counts["frac_best_gait"]) if counts is not None else math.nan,
            "best_cot": float(cot.min()) if len(cot) else math.nan, "median_cot": float(med),
            "frac_low": float((cot < COT_LOW).mean()) if len(cot) else math.nan,
            "spread": float((q3 - q1) / med) if len(cot) else math.nan,
            "rejected_median_cot": float(np.median(rej_cot)) if len(rej_cot) else math.nan,
            "median_iterations": float(pd.to_numeric(sel["iterations"]).median()),
            "median_wall_s": float(pd.to_numeric(sel["wall_s"]).median())}


def factor_table(records: pd.DataFrame) -> pd.DataFrame:
    """:func:`variant_metrics` and :func:`distances` per terrain x factor variant."""
    rows = []
    facts = records[records["variant"].map(family) == "factor"]
    order = list(dict.fromkeys(facts["variant"]))
    order = [REFERENCE] * (REFERENCE in order) + [v for v in order if v != REFERENCE]
    for terrain in terrain_order(facts["terrain"]):
        here = facts[facts["terrain"] == terrain]
        ref = _cot(here[here["variant"] == REFERENCE])
        for variant in order:
            sel = here[here["variant"] == variant]
            if len(sel):  # the reference's distance to itself is left out (NaN)
                far = distances(_cot(sel), ref) if variant != REFERENCE else distances(ref[:0], ref)
                rows.append({"terrain": terrain, "variant": variant, **variant_metrics(sel),
                             **far})
    return pd.DataFrame(rows)


def ladder_table(records: pd.DataFrame) -> pd.DataFrame:
    """:func:`variant_metrics` per rung of the formulation ladder, in rung order."""
    rows = []
    for variant, sel in records[records["variant"].map(family) == "ladder"].groupby("variant"):
        m = LADDER.match(variant)
        for terrain, tsel in sel.groupby("terrain"):
            rows.append({"rung": int(m.group(1)), "variant": variant, "change": m.group(2),
                         "terrain": terrain, **variant_metrics(tsel)})
    return pd.DataFrame(rows).sort_values(["terrain", "rung"]).reset_index(drop=True) \
        if rows else pd.DataFrame()


def _design(records: pd.DataFrame) -> pd.DataFrame:
    """One row per Morris design point: trajectory, point, knob values and the outputs."""
    from pipeline import screening

    rows = []
    for variant, sel in records[records["variant"].map(family) == "morris"].groupby("variant"):
        t, p = (int(g) for g in MORRIS.match(variant).groups())
        config = yaml.safe_load(sel["config_yaml"].dropna().iloc[0]) or {}
        x = screening.design_point(config)
        cot = _cot(sel)
        rows.append({"trajectory": t, "point": p, **dict(zip(screening.problem()["names"], x)),
                     "verified_rate": float(verified_mask(sel).mean()),
                     "median_cot": float(np.median(cot)) if len(cot) else math.nan})
    return pd.DataFrame(rows)


def morris_table(records: pd.DataFrame) -> pd.DataFrame:
    """Morris indices (SALib) of every knob for the verified rate and the median COT.

    Only complete trajectories (k + 1 points) enter; for the median COT also only
    trajectories whose every point has a verified solve (``trajectories`` says how many).
    """
    from SALib.analyze import morris

    from pipeline import screening

    design = _design(records)
    prob = screening.problem()
    per = prob["num_vars"] + 1
    rows = []
    if design.empty:
        return pd.DataFrame()
    for output in ("verified_rate", "median_cot"):
        full = design.groupby("trajectory").filter(
            lambda g: len(g) == per and np.isfinite(g[output]).all())
        full = full.sort_values(["trajectory", "point"])
        if full.empty:
            continue
        res = morris.analyze(prob, full[prob["names"]].to_numpy(), full[output].to_numpy(),
                             num_levels=screening.LEVELS, seed=screening.SEED)
        for i, name in enumerate(prob["names"]):
            rows.append({"output": output, "knob": name, "mu_star": float(res["mu_star"][i]),
                         "sigma": float(res["sigma"][i]),
                         "mu_star_conf": float(res["mu_star_conf"][i]),
                         "trajectories": int(full["trajectory"].nunique())})
    return pd.DataFrame(rows)
