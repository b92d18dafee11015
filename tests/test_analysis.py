"""Tests of analysis/: Table II, COT histograms and walking tiles from a small real sweep.

One real sweep (nodes [7, 7, 7, 3], 3 seeds on flat ground and on the 0.1 rad ramp, about
20-40 s) is run once for the module; every test then reads only the stored run.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis import histograms, tiles
from analysis import table2 as t2
from analysis.common import PAPER_TERRAINS, best_solves, paper_table2
from pipeline.config import CONF_DIR, compose
from pipeline.run import run
from pipeline.store import load_records
from pipeline.terrain import ground_height

TERRAINS = ("flat", "ramp_up_0.1")
SEEDS = 3


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    runs = tmp_path_factory.mktemp("runs")
    cfg = compose(["nodes=[7,7,7,3]", "sweep.name=a", f"sweep.seeds={SEEDS}", "sweep.n_jobs=1",
                   "sweep.backend=sequential", f"paths.runs={runs}",
                   "sweep.terrains=[" + ",".join(TERRAINS) + "]"])
    run(cfg, progress=False)
    return runs / "a"


@pytest.fixture(scope="module")
def records(run_dir) -> pd.DataFrame:
    rec = load_records(run_dir)
    assert len(rec) == SEEDS * len(TERRAINS)
    return rec


# ------------------------------------------------------------------------ paper table
def test_paper_table_transcription():
    paper = paper_table2()
    assert list(paper.index) == list(PAPER_TERRAINS)
    known = {p.stem for p in (CONF_DIR / "terrain").glob("*.yaml")}
    assert set(paper.index) <= known
    assert paper.loc["flat", "cot"] == pytest.approx(0.096)
    assert paper.loc["stair_up", "step_time_s"] == pytest.approx(1.16)
    assert paper.loc["ramp_down_0.2", "dt_4"] == pytest.approx(0.023)
    assert paper.loc["flat", "dt_4"] == pytest.approx(1e-5)
    assert (paper[["cot", "step_time_s", "dt_1", "dt_2", "dt_3", "dt_4"]] > 0).all().all()
    first = Path(t2.__file__).with_name("paper_table2.csv").read_text().splitlines()[0]
    assert first.startswith("#") and "Chao & Hur, Table II" in first


# ------------------------------------------------------------------------ Table II
def test_table_agrees_with_direct_pandas(records):
    table = t2.table2(records).set_index("terrain")
    assert list(table.index) == list(TERRAINS)
    by = records.groupby("terrain")
    ok = records[records["verified"]]
    for terrain in TERRAINS:
        row = table.loc[terrain]
        rec = records[records["terrain"] == terrain]
        assert row["n_solves"] == len(rec) == SEEDS
        assert row["n_verified"] == int(rec["verified"].sum())
        assert row["verified_rate"] == pytest.approx(by["verified"].mean()[terrain])
        assert row["wall_s_median"] == pytest.approx(by["wall_s"].median()[terrain])
        assert row["paper_cot"] == pytest.approx(paper_table2().loc[terrain, "cot"])
        okt = ok[ok["terrain"] == terrain]
        if len(okt):
            best = okt.loc[okt["cot"].idxmin()]
            assert row["cot"] == pytest.approx(okt["cot"].min())
            assert row["best_seed"] == best["seed"]
            assert row["step_time_s"] == pytest.approx(best["step_time"])
            assert row["speed_mps"] == pytest.approx(best["speed"])
            for c in t2.DT_COLUMNS:
                assert row[f"{c}_s"] == pytest.approx(best[c])
            assert row["cot_median"] == pytest.approx(okt["cot"].median())
            assert row["n_cot_below"] == int((okt["cot"] < 0.2).sum())
            assert row["frac_cot_below"] == pytest.approx((okt["cot"] < 0.2).sum() / len(rec))
        else:
            assert np.isnan(row["cot"]) and pd.isna(row["best_seed"])
        assert row["verified_rate_ci_lo"] <= row["verified_rate"] <= row["verified_rate_ci_hi"]
        assert row["frac_cot_below_ci_lo"] <= row["frac_cot_below"] <= row["frac_cot_below_ci_hi"]
    # at these node counts flat ground converges from some seeds: the table has a best gait
    assert table.loc["flat", "n_verified"] >= 1


def test_terrain_without_verified_solve_gives_clear_row(records):
    rec = records.copy()
    rec.loc[rec["terrain"] == "ramp_up_0.1", "verified"] = False
    table = t2.table2(rec).set_index("terrain")
    row = table.loc["ramp_up_0.1"]
    assert row["n_solves"] == SEEDS and row["n_verified"] == 0
    assert row["verified_rate"] == 0.0
    assert row["verified_rate_ci_lo"] == 0.0 and row["verified_rate_ci_hi"] == 0.0
    assert np.isnan(row["cot"]) and np.isnan(row["cot_median"]) and pd.isna(row["best_seed"])
    assert row["n_cot_below"] == 0 and row["frac_cot_below"] == 0.0
    assert row["paper_cot"] == pytest.approx(0.170)  # the paper's side is still there
    # the other terrain is unaffected, bootstrap intervals included
    full = t2.table2(records).set_index("terrain")
    pd.testing.assert_series_equal(table.loc["flat"], full.loc["flat"])
    # nothing verified anywhere, and no record at all
    rec["verified"] = False
    none = t2.table2(rec)
    assert (none["verified_rate"] == 0).all() and none["cot"].isna().all()
    empty = t2.table2(records.iloc[0:0])
    assert empty.empty and "cot" in empty.columns
    md = t2.to_markdown(none)
    assert "ramp_up_0.1" in md and "0/3" in md


def test_bootstrap_is_seeded_and_brackets_the_rate():
    x = np.array([1, 0, 1, 1, 0, 1, 0, 1, 1, 1], dtype=float)
    a = t2.bootstrap_ci(x, np.random.default_rng(7))
    b = t2.bootstrap_ci(x, np.random.default_rng(7))
    assert a == b
    assert a[0] < x.mean() < a[1]
    assert 0.0 <= a[0] and a[1] <= 1.0
    assert all(np.isnan(t2.bootstrap_ci([], np.random.default_rng(0))))


def test_write_table_and_cli(run_dir, records, tmp_path):
    out = tmp_path / "table"
    assert t2.main(["--run", str(run_dir), "--out", str(out)]) == 0
    for name in ("table2.md", "table2.csv", "table2.tex"):
        assert (out / name).stat().st_size > 200
    csv = pd.read_csv(out / "table2.csv").set_index("terrain")
    direct = t2.table2(records).set_index("terrain")
    np.testing.assert_allclose(csv["cot"], direct["cot"], rtol=1e-5)
    np.testing.assert_allclose(csv["verified_rate"], direct["verified_rate"])
    md = (out / "table2.md").read_text()
    tex = (out / "table2.tex").read_text()
    for terrain in TERRAINS:
        assert terrain in md
        assert terrain.replace("_", r"\_") in tex
    assert r"\begin{tabular}" in tex and r"\bottomrule" in tex


# ------------------------------------------------------------------------ histograms
def test_histograms_are_written(run_dir, records, tmp_path):
    assert histograms.main(["--run", str(run_dir), "--out", str(tmp_path)]) == 0
    for name in ("cot_histograms.png", "cot_ecdf.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    for name in ("cot_histograms.pdf", "cot_ecdf.pdf"):
        assert (tmp_path / name).stat().st_size > 1_000
    # one set of bins for every terrain, from 0, covering the verified COTs
    bins = histograms.common_bins(records)
    assert bins[0] == 0 and np.all(np.diff(bins) > 0)
    np.testing.assert_allclose(np.diff(bins), bins[1] - bins[0])
    ok = records.loc[records["verified"], "cot"]
    if len(ok):
        assert bins[-1] >= np.quantile(ok, 0.98)
    # a terrain (here: all) without verified solves still gives a figure
    rec = records.copy()
    rec["verified"] = False
    paths = histograms.plot_histograms(rec, tmp_path / "none")
    assert paths["hist_png"].stat().st_size > 10_000


# ------------------------------------------------------------------------ tiles
def test_snapshot_nodes_cover_the_contact_events():
    node = np.array([0, 1, 2, 3, 4, 0, 1, 2, 3, 4, 0, 1, 2, 0, 1, 2])
    dom = np.repeat([0, 1, 2, 3], [5, 5, 3, 3])
    t = np.concatenate([np.linspace(0, 0.4, 5), np.linspace(0.4, 0.8, 5),
                        np.linspace(0.8, 0.82, 3), np.linspace(0.82, 1.0, 3)])
    picks = tiles.snapshot_nodes(t, node, 6)
    assert len(picks) == 6
    assert {0, 5, 10, 13, 15} <= set(picks)  # every domain start and the last node
    assert np.all(np.diff(t[picks]) > 0)
    assert len(set(dom[picks])) == 4
    few = tiles.snapshot_nodes(t, node, 3)
    assert len(few) == 3 and few[0] == 0 and few[-1] == 15


def test_tiles_are_written(run_dir, records, tmp_path):
    assert tiles.main(["--run", str(run_dir), "--out", str(tmp_path)]) == 0
    png = tmp_path / "walking_tiles.png"
    assert png.stat().st_size > 10_000
    rec = records.copy()
    rec["verified"] = False
    path = tiles.plot_tiles(run_dir, tmp_path, records=rec, filename="none.png")
    assert path.stat().st_size > 10_000


def test_tile_geometry_stands_on_the_terrain(run_dir, records):
    best = best_solves(records)
    if best.empty:
        pytest.skip("no verified solve in the small run")
    for terrain, rec in best.iterrows():
        rec = rec.copy()
        rec["terrain"] = terrain
        gait = tiles._Gait(run_dir, rec)
        for k, pts in enumerate(gait.points):
            # the torso is upright above the hip, the hip above both knees and ankles
            assert pts["shoulder"][1] > pts["torso"][1] + 0.3
            for leg in ("A", "B"):
                assert pts["torso"][1] > pts[f"shank_{leg}"][1] > pts[f"foot_{leg}"][1] - 0.05
            # loaded contact points lie on the terrain line; none is below it
            for c, loaded in gait.loaded.items():
                z_ground = float(ground_height(gait.cfg.terrain, pts[c][0]))
                assert pts[c][1] >= z_ground - 2e-3
                if loaded[k]:
                    assert abs(pts[c][1] - z_ground) < 2e-3
        assert any(v.any() for v in gait.loaded.values())
