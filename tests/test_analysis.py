"""Tests of analysis/: Table II, distinct optima, COT histograms, walking tiles, phase
portraits, the report and the exploration notebook, from a small real sweep.

One real sweep (nodes [7, 7, 7, 3], stage 1 only, 3 seeds on flat ground and on the 0.1 rad
ramp, about 20-40 s) is run once for the module; every test then reads only the stored run.
The polish is solved and verified in tests/test_objective.py; here it would cost 3-4x the
sweep's time and, at this size, leave the ramp without a verified gait (measured: 3/6 against
6/6 verified), i.e. less of the analysis exercised.
"""
from __future__ import annotations

import re
import shutil
import sys
from itertools import combinations
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis import animation, drawing, energy, histograms, optima, portraits, report, tiles
from analysis import table2 as t2
from analysis.gaits import Gait
from analysis.common import (PAPER_TERRAINS, best_record, best_solves, paper_table2,
                             terrain_order)
from pipeline.config import CONF_DIR
from pipeline.compose import compose
from pipeline.run import run
from pipeline.store import load_records
from pipeline.terrain import ground_height

from presets import SMALL

TERRAINS = ("flat", "ramp_up_0.1")
SEEDS = 3
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    runs = tmp_path_factory.mktemp("runs")
    cfg = compose([*SMALL, "sweep.name=a", f"sweep.seeds={SEEDS}", "sweep.n_jobs=1",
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
    # a sweep without a polish stage says so: no stage-1 COT, no polish kept
    assert table["stage1_cot_median"].isna().all() and (table["n_polished"] == 0).all()


def test_table_counts_the_polish_columns(records):
    """Stage 1's median COT over the verified solves, the polished median over those kept."""
    rec = records[records["terrain"] == "flat"].copy()
    rec["stage1_cot"] = [0.05, 0.07, 0.5]
    rec["polish_status"] = ["polished", "polished", "failed: Infeasible_Problem_Detected"]
    rec["cot"] = [0.02, 0.03, 0.5]
    rec["verified"] = [True, True, False]
    row = t2.table2(rec).set_index("terrain").loc["flat"]
    assert row["stage1_cot_median"] == pytest.approx(0.06)  # 0.5 is not verified
    assert row["polished_cot_median"] == pytest.approx(0.025)
    assert row["n_polished"] == 2 and row["cot"] == pytest.approx(0.02)
    md = t2.to_markdown(t2.table2(rec))
    assert "0.06" in md and "0.025" in md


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
    # the README's short table: one line per terrain, a dash for a COT nothing verified
    short = t2.compact(none).splitlines()
    assert len(short) == 2 + len(none)
    assert all("0/3" in line and "| – (" in line for line in short[2:])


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
    for name in ("table2.md", "table2.csv", "table2.tex", "table2_compact.md"):
        assert (out / name).stat().st_size > 200
    csv = pd.read_csv(out / "table2.csv").set_index("terrain")
    direct = t2.table2(records).set_index("terrain")
    np.testing.assert_allclose(csv["cot"], direct["cot"], rtol=1e-5)
    np.testing.assert_allclose(csv["verified_rate"], direct["verified_rate"])
    np.testing.assert_array_equal(csv["n_distinct_gaits"], direct["n_distinct_gaits"])
    md = (out / "table2.md").read_text()
    tex = (out / "table2.tex").read_text()
    for terrain in TERRAINS:
        assert terrain in md
        assert terrain.replace("_", r"\_") in tex
    assert r"\begin{tabular}" in tex and r"\bottomrule" in tex
    assert "distinct gaits" in md and "distinct gaits" in tex
    # --seeds N: the table of seeds 0..N-1 is the table of those records
    first = tmp_path / "first"
    assert t2.main(["--run", str(run_dir), "--out", str(first), "--seeds", "2"]) == 0
    part = pd.read_csv(first / "table2.csv").set_index("terrain")
    sub = t2.table2(records[records["seed"] < 2]).set_index("terrain")
    np.testing.assert_array_equal(part["n_solves"], sub["n_solves"])
    assert (part["n_solves"] == 2).all()
    np.testing.assert_allclose(part["cot"], sub["cot"], rtol=1e-5)
    assert t2.main(["--run", str(run_dir), "--out", str(first), "--seeds", "0"]) == 2


# ------------------------------------------------------------------------ histograms
def test_histograms_are_written(run_dir, records, tmp_path):
    assert histograms.main(["--run", str(run_dir), "--out", str(tmp_path)]) == 0
    for name in ("cot_histograms.png", "cot_ecdf.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    for name in ("cot_histograms.pdf", "cot_ecdf.pdf"):
        assert (tmp_path / name).stat().st_size > 1_000
    # one set of bins for every terrain, centred on 0, w, 2w, ..., covering the verified COTs
    bins = histograms.common_bins(records)
    w = bins[1] - bins[0]
    assert bins[0] == pytest.approx(-w / 2) and np.all(np.diff(bins) > 0)
    np.testing.assert_allclose(np.diff(bins), w)
    centres = (bins[:-1] + bins[1:]) / 2 / w
    np.testing.assert_allclose(centres, np.round(centres), atol=1e-9)
    # a gait at a round COT (0.0999 and 0.1001 around tan 0.1) falls in one bin
    b = histograms.common_bins(records, cot_max=0.4)  # width 0.01 at the default 30 bins
    assert np.digitize(0.0999, b) == np.digitize(0.1001, b)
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
        gait = Gait(run_dir, rec)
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
        # the hip moves forward by one step and rises by d tan(alpha) (0 on flat ground)
        q, d = gait.arrays["q"], float(rec["step_length"])
        assert q[-1, 0] - q[0, 0] == pytest.approx(d, abs=1e-6)
        assert q[-1, 1] - q[0, 1] == pytest.approx(d * np.tan(gait.cfg.terrain.slope), abs=1e-6)
    assert {"flat", "ramp_up_0.1"} <= set(best.index)


def test_walk_ground_follows_consecutive_steps():
    # colours follow the physical leg: A of one step is drawn as B in the next
    colours = drawing.leg_colours
    assert colours(0)["A"] == colours(1)["B"] == colours(2)["A"]
    assert colours(0)["B"] == colours(1)["A"]
    stairs = compose(["terrain=stair_up"]).terrain
    length, steps = stairs.tread, 4
    assert animation.step_rise(stairs, length) == pytest.approx(stairs.stair_height)
    for i in range(steps):  # tread i, at height i h, around the stance toe of step i
        # (>= 12 cm from the edges: the default envelope stair rises before an edge)
        for x in (stairs.stair_w_back + 0.12, 0.0, stairs.stair_w_front - 0.12):
            z = animation.walk_ground(stairs, i * length + x, length, steps)
            assert z == pytest.approx(i * stairs.stair_height, abs=1e-4)  # smoothed edges
    xs = np.linspace(-1.0, steps * length + 0.5, 4001)
    z = animation.walk_ground(stairs, xs, length, steps)
    assert np.max(np.abs(np.diff(z))) < 0.5 * stairs.stair_height  # no jump between steps
    assert z.max() - z.min() == pytest.approx((steps + 1) * stairs.stair_height, abs=1e-3)
    ramp = compose(["terrain=ramp_up_0.1"]).terrain
    np.testing.assert_allclose(animation.walk_ground(ramp, xs, 0.3, steps), xs * np.tan(0.1),
                               atol=1e-12)
    assert animation.step_rise(ramp, 0.3) == pytest.approx(0.3 * np.tan(0.1))


def test_walking_gif(run_dir, records, tmp_path):
    from PIL import Image

    best = best_solves(records)
    if best.empty:
        pytest.skip("no verified solve in the small run")
    steps, fps = 2, 10  # 15 frames: what is tested is the walk, not the frame count
    gif = animation.walking_gif(records, run_dir, tmp_path, steps=steps, fps=fps)
    first = next(t for t in terrain_order(records["terrain"]) if t in best.index)
    assert gif.terrain == first
    rec = best_record(best, first)
    assert gif.seed == int(rec["seed"])
    assert gif.path.is_file() and gif.path.suffix == ".gif"
    with Image.open(gif) as im:
        n_frames = im.n_frames
    assert steps * 5 < n_frames <= gif.n_frames
    # real speed: evenly spaced frames at 1/fps over the whole walk
    assert gif.t[0] == 0 and gif.t[-1] == pytest.approx(steps * rec["step_time"], rel=1e-6)
    dt = np.diff(gif.t)
    assert np.all(dt <= 1 / fps + 1e-12) and np.all(dt >= 0.9 / fps)
    # the hip advances by about steps step lengths, and rises along the terrain
    hip = gif.hip
    assert hip.shape == (gif.n_frames, 2)
    assert hip[-1, 0] - hip[0, 0] == pytest.approx(steps * rec["step_length"], rel=0.02,
                                                   abs=5e-3)
    cfg = Gait(run_dir, rec).cfg.terrain
    rise = animation.step_rise(cfg, rec["step_length"])
    assert hip[-1, 1] - hip[0, 1] == pytest.approx(steps * rise, abs=5e-3)
    # consecutive steps join: no jump of the hip between frames
    assert np.max(np.linalg.norm(np.diff(hip, axis=0), axis=1)) < 2 * rec["speed"] / fps + 0.02
    # every other terrain with a verified gait: the frames follow its terrain as well
    for terrain in best.index:
        rec_t = best_record(best, terrain)
        gait = Gait(run_dir, rec_t)
        walk = animation.walking_frames(gait, steps=2, fps=fps)
        assert walk.hip[-1, 0] - walk.hip[0, 0] == pytest.approx(2 * rec_t["step_length"],
                                                                 rel=0.02, abs=5e-3)
        assert walk.hip[-1, 1] - walk.hip[0, 1] == pytest.approx(
            2 * animation.step_rise(gait.cfg.terrain, rec_t["step_length"]), abs=5e-3)
        for pts, loaded in zip(walk.points, walk.loaded, strict=True):  # feet on the ground
            for c in loaded:
                z_ground = float(animation.walk_ground(gait.cfg.terrain, pts[c][0],
                                                   walk.step_length, 2))
                assert abs(pts[c][1] - z_ground) < 0.015  # linear interpolation of q
    # the CLI, on the last terrain with a verified gait
    last = best.index[-1]
    assert tiles.main(["--run", str(run_dir), "--out", str(tmp_path / "cli"), "--gif",
                       "--steps", "1", "--terrains", last]) == 0
    assert (tmp_path / "cli" / f"walking_{last}.gif").stat().st_size > 1_000
    rec_none = records.copy()
    rec_none["verified"] = False
    with pytest.raises(ValueError, match="verified"):
        animation.walking_gif(rec_none, run_dir, tmp_path / "none")


# ------------------------------------------------------------------------ distinct optima
def _same(a: pd.Series, b: pd.Series, rtol=optima.COT_RTOL, l_atol=optima.STEP_LENGTH_ATOL,
          t_atol=optima.STEP_TIME_ATOL) -> bool:
    return (abs(a["cot"] - b["cot"]) <= rtol * b["cot"]
            and abs(a["step_length"] - b["step_length"]) <= l_atol
            and abs(a["step_time"] - b["step_time"]) <= t_atol)


def test_optima_agree_with_direct_pandas(records):
    gaits = optima.distinct_gaits(records)
    counts = optima.gait_counts(records).set_index("terrain")
    labels = optima.assign_gaits(records)
    ok = records[records["verified"] & np.isfinite(records["cot"])]
    assert labels.notna().sum() == len(ok) and labels[~records.index.isin(ok.index)].isna().all()
    table = t2.table2(records).set_index("terrain")
    two_stage1 = optima.distinct_gaits(records.assign(stage1_cot=1.0 + records["seed"] % 2))
    for terrain in TERRAINS:
        okt = ok[ok["terrain"] == terrain]
        g = gaits[gaits["terrain"] == terrain]
        # every verified seed is in exactly one gait; the counts add up
        seeds = [int(s) for row in g["seeds"] for s in row.split(",")]
        assert sorted(seeds) == sorted(okt["seed"])
        # no polish in this sweep: no stage-1 origin; with two stage-1 gaits (odd and even
        # seeds) every verified seed is counted once among its gait's origins
        assert (g["stage1_origins"] == "–").all()
        g1 = two_stage1[two_stage1["terrain"] == terrain]
        origins = [x.split(" (") for row in g1["stage1_origins"] for x in row.split(", ")]
        assert sum(int(n.rstrip(")")) for _, n in origins) == len(okt)
        assert {float(c) for c, _ in origins} <= {1.0, 2.0}
        assert g["n_seeds"].sum() == len(okt) == counts.loc[terrain, "n_verified"]
        np.testing.assert_allclose(g["frac_seeds"], g["n_seeds"] / SEEDS)
        assert len(g) == counts.loc[terrain, "n_distinct_gaits"]
        assert table.loc[terrain, "n_distinct_gaits"] == len(g)
        assert list(g["gait"]) == list(range(1, len(g) + 1))
        if not len(okt):
            continue
        # gait 1 bounded like itself; every gait's difference is told in known labels
        assert g["bounds_vs_best"].iloc[0] == "="
        for text in g["bounds_vs_best"].iloc[1:]:
            assert text == "=" or all(x[0] in "+-" and len(x) > 1 for x in text.split())
        # gait 1 is Table II's best gait; gaits come in increasing COT
        assert g["cot"].iloc[0] == pytest.approx(okt["cot"].min())
        assert g["best_seed"].iloc[0] == table.loc[terrain, "best_seed"]
        assert np.all(np.diff(g["cot"]) >= 0)
        # members lie within the tolerances of their gait's best solve ...
        lab = labels[okt.index]
        for _, members in okt.groupby(lab):
            best = members.sort_values(["cot", "seed"]).iloc[0]
            assert all(_same(m, best) for _, m in members.iterrows())
        # ... and the best solves of two gaits differ
        leaders = [okt[okt["seed"] == s].iloc[0] for s in g["best_seed"]]
        for a, b in combinations(leaders, 2):
            assert not _same(b, a)
        # limits: huge tolerances give one gait with every verified seed, zero tolerances
        # one gait per distinct (COT, step length, step time)
        one = optima.distinct_gaits(okt, cot_rtol=1e9, step_length_atol=1e9, step_time_atol=1e9)
        assert len(one) == 1 and one["n_seeds"].iloc[0] == len(okt)
        exact = optima.distinct_gaits(okt, cot_rtol=0, step_length_atol=0, step_time_atol=0)
        assert len(exact) == len(okt[["cot", "step_length", "step_time"]].drop_duplicates())
    # the brief's example: verified flat seeds at the same COT (within the tolerances) form
    # one gait whose count is the number of verified flat seeds
    flat = ok[ok["terrain"] == "flat"]
    rec = records.copy()
    jitter = np.linspace(0.0, 1.0, len(flat))
    rec.loc[flat.index, "cot"] = flat["cot"].min() * (1 + 0.005 * jitter)
    rec.loc[flat.index, "step_length"] = flat["step_length"].iloc[0] + 0.002 * jitter
    rec.loc[flat.index, "step_time"] = flat["step_time"].iloc[0] - 0.002 * jitter
    g = optima.distinct_gaits(rec)
    g = g[g["terrain"] == "flat"]
    assert len(g) == 1 and g["n_seeds"].iloc[0] == len(flat)
    assert g["frac_verified"].iloc[0] == 1.0
    assert t2.table2(rec).set_index("terrain").loc["flat", "n_distinct_gaits"] == 1


def test_stage1_origins_group_greedily_and_count():
    # 0.128 is within 1 % of 0.127, 0.130 is not; 0.2025 and 0.203 join 0.202; NaN skipped
    got = optima.stage1_origins([0.202, 0.127, 0.2025, np.nan, 0.128, 0.203, 0.130])
    assert got == [(0.202, 3), (0.127, 2), (0.130, 1)]
    assert optima.origins_text(got) == "0.202 (3), 0.127 (2), 0.13 (1)"
    assert optima.origins_text(optima.stage1_origins([np.nan])) == "–"


def test_optima_grouping_is_greedy_on_the_best_solve():
    rec = pd.DataFrame({
        "terrain": ["flat"] * 6 + ["stair_up"], "seed": [0, 1, 2, 3, 4, 5, 0],
        "verified": [True, True, True, True, False, True, True],
        "cot": [1.000, 1.008, 1.016, 1.0, 0.5, np.nan, 2.0],
        "step_length": [0.30, 0.30, 0.30, 0.32, 0.30, 0.30, 0.5],
        "step_time": [0.60, 0.604, 0.60, 0.60, 0.60, 0.60, 1.0],
        "speed": [0.5] * 7})
    lab = optima.assign_gaits(rec)
    # 1.016 is 1.6 % above the best solve: a new gait, even though it is within 1 % of
    # 1.008 (no chaining); 3 differs by 2 cm; 4 is not verified, 5 has no COT
    assert lab.tolist()[:4] == [1, 1, 3, 2] and lab[[4, 5]].isna().all()
    assert lab[6] == 1  # numbered within its terrain
    gaits = optima.distinct_gaits(rec).set_index(["terrain", "gait"])
    assert gaits.loc[("flat", 1), "seeds"] == "0,1"
    assert gaits.loc[("flat", 1), "frac_seeds"] == pytest.approx(2 / 6)
    assert gaits.loc[("flat", 1), "frac_verified"] == pytest.approx(2 / 4)
    assert gaits.loc[("flat", 1), "cot_max"] == pytest.approx(1.008)
    assert list(gaits.loc["flat"].index) == [1, 2, 3]
    assert optima.gait_counts(rec).set_index("terrain")["n_distinct_gaits"].to_dict() == \
        {"flat": 3, "stair_up": 1}
    # Good-Turing: flat's gaits 2 and 3 have one seed each among 4 verified; stair_up 1 of 1
    counts = optima.gait_counts(rec).set_index("terrain")
    assert counts["n_single_seed_gaits"].to_dict() == {"flat": 2, "stair_up": 1}
    assert counts["p_new_gait"].to_dict() == pytest.approx({"flat": 0.5, "stair_up": 1.0})
    md = optima.to_markdown(optima.distinct_gaits(rec), optima.gait_counts(rec))
    assert "| 0.500 |" in md and "Good-Turing" in md
    looser = optima.assign_gaits(rec, cot_rtol=0.02, step_length_atol=0.05)
    assert looser.tolist()[:4] == [1, 1, 1, 1]
    with pytest.raises(ValueError, match="cot_rtol"):
        optima.assign_gaits(rec, cot_rtol=-0.1)
    empty = optima.distinct_gaits(rec.iloc[0:0])
    assert empty.empty and list(empty.columns) == list(optima.GAIT_COLUMNS)


def test_optima_cli(run_dir, tmp_path):
    assert optima.main(["--run", str(run_dir), "--out", str(tmp_path)]) == 0
    md = (tmp_path / "optima.md").read_text()
    assert "distinct gaits" in md and "5 mm" in md
    csv = pd.read_csv(tmp_path / "optima.csv")
    assert list(csv.columns) == list(optima.GAIT_COLUMNS)


# ------------------------------------------------------------------------ energy budget
def test_energy_budget_closes_on_every_verified_gait(run_dir, records, tmp_path):
    budget = energy.energy_budget(records)
    ok = records[records["verified"] & np.isfinite(records["cot"])]
    assert sorted(zip(budget["terrain"], budget["seed"])) == \
        sorted(zip(ok["terrain"], ok["seed"]))
    # m g drop = impacts - net work, with the drop recomputed from the terrain and the
    # robot's mass: a wrong sign of the slope or a wrong mass breaks it by m g d tan(alpha)
    mgd = budget["abs_work_J"] / budget["cot"]  # m g d, J
    assert (budget["closure_J"].abs() <= 0.02 * mgd).all(), budget
    assert (budget["abs_work_J"] >= budget["net_work_J"].abs() - 1e-9).all()
    sign = {"flat": 0.0, "ramp_up_0.1": -1.0}
    for terrain, s in sign.items():
        drop = budget.loc[budget["terrain"] == terrain, "drop_m"]
        assert (np.sign(drop) == s).all(), (terrain, drop)
    assert budget.loc[budget["potential_J"] <= 0, "impact_share"].isna().all()
    assert energy.drop_per_step(-0.1, 0.0, 0.5) == pytest.approx(0.5 * np.tan(0.1))
    assert energy.drop_per_step(0.0, -0.1, 0.5) == pytest.approx(0.1)
    assert energy.main(["--run", str(run_dir), "--out", str(tmp_path)]) == 0
    md = (tmp_path / "energy.md").read_text()
    assert all(f"| {t} |" in md for t in TERRAINS)
    assert len(pd.read_csv(tmp_path / "energy.csv")) == len(budget)
    assert energy.main(["--run", str(tmp_path / "nowhere")]) == 2
    old = records.drop(columns="impact_loss")  # a run from before the column: no budget
    assert energy.energy_budget(old).empty
    assert "No verified solve" in energy.to_markdown(energy.budget_table(old))


# ------------------------------------------------------------------------ phase portraits
def test_state_interpolant_passes_through_the_nodes(run_dir, records):
    best = best_solves(records)
    if best.empty:
        pytest.skip("no verified solve in the small run")
    gait = Gait(run_dir, best_record(best, best.index[0]))
    arrays = gait.arrays
    pieces = portraits.state_curves(arrays, n_points=3)  # tau = 0, 1/2, 1: the nodes
    assert len(pieces) == len(np.unique(arrays["domain"]))
    for d, piece in enumerate(pieces):
        sel = arrays["domain"] == d
        np.testing.assert_allclose(piece["t"], arrays["t"][sel], atol=1e-9)
        np.testing.assert_allclose(piece["q"], arrays["q"][sel], atol=1e-4)
        np.testing.assert_allclose(piece["dq"], arrays["dq"][sel], atol=1e-2)
    assert portraits.stance_and_swing(gait) == ("A", "B")
    spans = portraits.domain_spans(arrays)
    assert spans[0][0] == 0.0 and spans[-1][1] == pytest.approx(best.iloc[0]["step_time"])


def test_portraits_are_written(run_dir, records, tmp_path):
    assert portraits.main(["--run", str(run_dir), "--out", str(tmp_path)]) == 0
    for name in ("phase_portraits.png", "forces_torques.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    for name in ("phase_portraits.pdf", "forces_torques.pdf"):
        assert (tmp_path / name).stat().st_size > 1_000
    rec = records.copy()
    rec["verified"] = False  # nothing to draw: a figure that says so
    paths = portraits.plot_portraits(run_dir, tmp_path / "none", records=rec)
    assert paths["portraits_png"].stat().st_size > 5_000


# ------------------------------------------------------------------------ report
def test_report_links_every_file(run_dir, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(run_dir, run)  # the report's default folder lies inside the run
    assert report.main(["--run", str(run), "--resamples", "200", "--gif-steps", "1"]) == 0
    out = run / "report"
    md = (out / "report.md").read_text()
    links = set(re.findall(r"\]\(([^)\s]+)\)", md))
    assert links, md
    for link in links:
        assert not Path(link).is_absolute()
        assert (out / link).is_file() and (out / link).stat().st_size > 0, link
    written = {p.name for p in out.iterdir()} - {"report.md"}
    assert written == links  # every file is linked, and nothing else
    assert {"table2.md", "table2.csv", "table2.tex", "optima.md", "optima.csv",
            "cot_histograms.png", "cot_histograms.pdf", "cot_ecdf.png", "cot_ecdf.pdf",
            "walking_tiles.png", "phase_portraits.png", "phase_portraits.pdf",
            "forces_torques.png", "forces_torques.pdf", "active_bounds.md",
            "active_bounds.csv", "energy.md", "energy.csv"} <= written
    if not best_solves(load_records(run)).empty:
        assert [n for n in written if n.endswith(".gif")]  # the walking animation
    for terrain in TERRAINS:
        assert terrain in md
    assert report.main(["--run", str(tmp_path / "nothing")]) == 2
    assert report.main(["--run", str(run_dir), "--seeds", "0"]) == 2  # no seed below 0


# ------------------------------------------------------------------------ notebook
def test_notebook_has_no_outputs():
    import nbformat

    nb = nbformat.read(str(REPO / "analysis" / "explore.ipynb"), as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(not c.outputs and c.execution_count is None for c in code)
    source = "\n".join(c.source for c in code)
    assert "HTO_RUN" in source and "load_records" in source


def test_notebook_executes_against_the_small_run(run_dir, tmp_path, monkeypatch):
    import nbformat
    from ipykernel.kernelspec import install
    from jupyter_client.kernelspec import KernelSpecManager
    from nbclient import NotebookClient

    # a kernel spec of this very interpreter (the venv), found before any user's "python3"
    prefix = tmp_path / "jupyter"
    install(kernel_name="hto-analysis-test", prefix=str(prefix))
    monkeypatch.setenv("JUPYTER_PATH", str(prefix / "share" / "jupyter"))
    spec = KernelSpecManager().get_kernel_spec("hto-analysis-test")
    assert Path(spec.argv[0]).resolve() == Path(sys.executable).resolve()
    out = tmp_path / "figures"
    monkeypatch.setenv("HTO_RUN", str(run_dir))  # the kernel inherits the environment
    monkeypatch.setenv("HTO_OUT", str(out))
    nb = nbformat.read(str(REPO / "analysis" / "explore.ipynb"), as_version=4)
    NotebookClient(nb, kernel_name="hto-analysis-test", timeout=600,
                   resources={"metadata": {"path": str(REPO / "analysis")}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 2  # the histograms and the ECDF (+ the tiles with a verified gait)
    assert (out / "cot_histograms.png").is_file()
    if not best_solves(load_records(run_dir)).empty:
        assert len(images) == 3 and list(out.glob("walking_tiles_*.png"))
    text = " ".join(str(o.get("data", {}).get("text/markdown", "")) for o in outputs)
    assert "Table II" in text and "Distinct local optima" in text


def test_terrain_contact_counts_penetrating_gaits_and_compares_runs(stored_run, tmp_path):
    """The terrain-contact summary from stored runs: a copy of the real record sunk 5 mm
    into the exact terrain is counted above the 2 mm gate; the clean one is not."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from analysis.terrain_contact import main as tc_main, write_terrain_contact

    run, res, _ = stored_run
    before = tmp_path / "before"
    shutil.copytree(run, before)
    path = next((before / "records").rglob("seed=*.parquet"))
    rec = pq.read_table(path).to_pandas()
    rec["res_terrain_penetration"] = 0.005
    pq.write_table(pa.Table.from_pandas(rec, preserve_index=False), path)
    files = write_terrain_contact({run.name: load_records(run),
                                   "before": load_records(before)}, tmp_path / "out")
    table = pd.read_csv(files["csv"])
    clean = table[table["run"] == run.name].iloc[0]
    sunk = table[table["run"] == "before"].iloc[0]
    assert clean["verified"] == sunk["verified"] == "1/1"
    assert clean["verified > 2 mm"] == 0 and sunk["verified > 2 mm"] == 1
    assert sunk["penetration mm (min/median/max)"] == "5 / 5 / 5"
    acc = float(res.residuals["contact_acceleration"])
    assert clean["contact acc. m/s² of IPOPT successes (min/median/max)"].startswith(f"{acc:.3g}")
    assert files["png"].stat().st_size > 10_000
    assert tc_main(["--run", str(tmp_path / "nothing")]) == 2
