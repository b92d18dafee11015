"""The one best-solve rule: the verified solve of lowest COT per terrain (ties: lowest seed).

Table II, the walking tiles, the phase portraits, the report and ``pipeline.validate`` all
pick their gait with :func:`best_solves`.
"""
from __future__ import annotations

import numpy as np
import pandas as pd


def verified_mask(records: pd.DataFrame) -> pd.Series:
    """Boolean mask of verified solves with a finite COT (missing flags count as False)."""
    verified = records["verified"].fillna(False).astype(bool)
    cot = pd.to_numeric(records["cot"], errors="coerce") if "cot" in records else np.nan
    return verified & np.isfinite(cot)


def best_solves(records: pd.DataFrame) -> pd.DataFrame:
    """The verified solve of lowest COT per terrain (ties: lowest seed).

    Parameters
    ----------
    records : pandas.DataFrame
        ``pipeline.store.load_records`` output (one row per solve).

    Returns
    -------
    pandas.DataFrame
        One row per terrain that has at least one verified solve, indexed by terrain, with
        all record columns. Terrains without a verified solve are absent.
    """
    if records.empty or "cot" not in records:
        return records.iloc[0:0].set_index("terrain")
    ok = records[verified_mask(records)]
    ok = ok.sort_values(["terrain", "cot", "seed"], kind="stable")
    return ok.drop_duplicates("terrain", keep="first").set_index("terrain")
