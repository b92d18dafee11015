"""Sensitivity attribution: guess distributions, the experiment as data, the statistics.

One real experiment (a default variant and a perturbed one that perturbs the default's best
gait) runs as a subprocess on the reduced problem; the analysis reads it back.
"""
import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from analysis import sensitivity
from pipeline import screening
from pipeline.compose import compose
from pipeline.config import ConfigError, GuessKind
from pipeline.guess import block_ranges, random_guess
from pipeline.nlp import build_problem
from pipeline.variants import compose_variants

from presets import SMALL

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def prob():
    cfg = compose(SMALL)
    return cfg, build_problem(cfg)


def _guess(prob, kind, seed=0, **kw):
    cfg, p = prob
    g = dataclasses.replace(cfg.guess, kind=GuessKind[kind], **kw)
    return p.unpack(random_guess(p, g, 0, "flat", seed))


@pytest.mark.parametrize("kind", ["uniform", "bounds", "smooth"])
def test_every_guess_kind_is_seeded_and_within_bounds(prob, kind):
    cfg, p = prob
    a, b, c = _guess(prob, kind, 3), _guess(prob, kind, 3), _guess(prob, kind, 4)
    for name, blk in p.blocks.items():
        assert np.array_equal(a[name], b[name]), name  # same seed: bit for bit
    xa = p.pack(a) * p.scale
    assert np.all(xa >= p.lbx * p.scale - 1e-12) and np.all(xa <= p.ubx * p.scale + 1e-12)
    assert not np.array_equal(a["u"], c["u"])


def test_bounds_guess_spans_the_bounds_not_the_uniform_ranges(prob):
    cfg, p = prob
    u_lim = p.blocks["u"].ub.max()  # N m, the largest torque limit
    assert abs(_guess(prob, "uniform")["u"]).max() <= cfg.guess.u[1]
    assert abs(_guess(prob, "bounds")["u"]).max() > 0.8 * u_lim > cfg.guess.u[1]
    dt = _guess(prob, "bounds")["dt"]
    lo, hi = p.unpack(p.lbx)["dt"], p.unpack(p.ubx)["dt"]  # s, from the domain durations
    assert np.all((dt >= lo) & (dt <= hi))


def test_smooth_guess_varies_slowly_between_nodes():
    cfg = compose(["nodes=[21,21,21,5]"])
    prob = (cfg, build_problem(cfg))
    p = prob[1]
    def roughness(traj):  # mean |node-to-node change| of the torques within domains
        same = np.diff(p.node_domain) == 0
        return np.abs(np.diff(traj["u"], axis=0))[same].mean()
    assert roughness(_guess(prob, "smooth")) < 0.3 * roughness(_guess(prob, "uniform"))


def test_perturbed_guess_is_the_source_plus_scaled_noise(prob, monkeypatch):
    import pipeline.guess as guess

    cfg, p = prob
    centre = _guess(prob, "uniform", 9)  # any feasible-shaped gait stands in for a stored one
    monkeypatch.setattr(guess, "source_gait", lambda *a: (centre, "fake:flat:seed=9"))
    exact = _guess(prob, "perturbed", noise=0.0, source="fake")
    for name in ("q", "dq", "u", "dt", "step"):
        assert np.array_equal(exact[name], centre[name]), name
    noisy = _guess(prob, "perturbed", noise=0.05, source="fake")
    again = _guess(prob, "perturbed", noise=0.05, source="fake")
    assert all(np.array_equal(noisy[k], again[k]) for k in noisy)  # bit for bit
    lo, hi = block_ranges(p, cfg.guess, "dq")
    ratio = np.std(noisy["dq"] - centre["dq"]) / (0.05 * (hi - lo).mean())
    assert 0.8 < ratio < 1.2


def test_perturbed_needs_a_source():
    with pytest.raises(ConfigError, match="guess.source"):
        compose(["guess=perturbed"])


def test_morris_variants_in_the_experiment_are_the_generators():
    text = (ROOT / "conf/experiment/sensitivity.yaml").read_text()
    variants = yaml.safe_load(text)["sweep"]["variants"]
    stored = [v for v in variants if v["name"].startswith("morris_")]
    assert stored == screening.morris_variants()
    x = screening.design()
    assert x.shape == (screening.TRAJECTORIES * (len(screening.KNOBS) + 1), len(screening.KNOBS))


def test_the_ladder_climbs_from_the_paper_to_the_default(tmp_path):
    base, variants = compose_variants(["experiment=sensitivity", f"paths.runs={tmp_path}"])
    by = {v.name: v.cfg for v in variants}
    rungs = sorted(n for n in by if n.startswith("ladder_"))
    paper = compose(["formulation=paper"]).formulation
    top = dataclasses.replace(by[rungs[-1]].formulation, name="robust")
    assert dataclasses.replace(by[rungs[0]].formulation) == paper
    # the last rung is the default but for its name and per_terrain (stairs only: the ladder
    # is on flat ground); the study attributes the first stage alone
    assert [s.name for s in by["default"].method.stages] == ["explore"]
    assert by["default"].terrain_formulation == by["default"].formulation
    assert top == dataclasses.replace(by["default"].formulation, per_terrain={})
    for lower, upper in zip(rungs, rungs[1:]):  # one departure (one list item) per rung
        a, b = dataclasses.asdict(by[lower].formulation), dataclasses.asdict(by[upper].formulation)
        assert 1 <= sum(a[k] != b[k] for k in a) <= 2, (lower, upper)
    from pipeline.provenance import solve_config_yaml

    expect = screening.design()
    for i, v in enumerate(w for w in variants if w.name.startswith("morris_")):
        point = screening.design_point(yaml.safe_load(solve_config_yaml(v.cfg)))
        assert np.allclose(point, expect[i], atol=1e-5), v.name  # as stored, read back


def test_distances_measure_shift_and_identity():
    rng = np.random.default_rng(0)
    a = rng.normal(1.0, 0.1, 60)
    same = sensitivity.distances(a, a)
    assert same["w1"] == 0.0 and same["ks_p"] == 1.0
    far = sensitivity.distances(a + 0.5, a)
    assert abs(far["w1"] - 0.5) < 1e-12 and far["ks_p"] < 1e-6
    assert far["w1_lo"] <= far["w1"] <= far["w1_hi"]
    # the same gait to solver precision is no difference for the tests (1 % COT grid)
    twin = sensitivity.distances(np.full(30, 0.064190), np.full(30, 0.064185))
    assert twin["ks_p"] == 1.0 and twin["w1"] > 0
    assert np.isnan(sensitivity.distances(a[:1], a)["w1"])


def test_unverified_solves_never_enter_the_cot_distribution():
    recs = pd.DataFrame({"terrain": "flat", "variant": "x", "seed": range(4),
                         "verified": [True, True, False, False],
                         "success": [True, True, True, False],
                         "cot": [0.3, 0.5, 0.001, 0.002], "step_length": 0.3,
                         "step_time": [0.5, 0.6, 0.5, 0.5], "iterations": 100, "wall_s": 1.0})
    m = sensitivity.variant_metrics(recs)
    assert m["best_cot"] == 0.3 and m["median_cot"] == 0.4 and m["rejected"] == 1
    assert m["verified_rate"] == 0.5 and m["gaits"] == 2 and m["basin"] == 0.25


def test_a_variant_without_a_verified_solve_is_reported_and_drawn(tmp_path):
    recs = pd.DataFrame({"terrain": "flat", "variant": ["default"] * 3 + ["none"] * 3,
                         "seed": [0, 1, 2] * 2, "verified": [True] * 3 + [False] * 3,
                         "success": [True] * 3 + [True, False, False],
                         "cot": [0.06, 0.061, 0.06, 0.001, np.nan, np.nan], "step_length": 0.3,
                         "step_time": 0.6, "iterations": 100, "wall_s": 1.0})
    table = sensitivity.factor_table(recs).set_index("variant")
    assert table.loc["none", "verified"] == 0 and table.loc["none", "rejected"] == 1
    assert np.isnan(table.loc["none", "best_cot"]) and np.isnan(table.loc["none", "w1"])
    assert sensitivity.ecdf_figure(recs, tmp_path).is_file()


def test_morris_finds_the_knob_that_matters():
    x = screening.design()
    names = screening.problem()["names"]
    rows = []
    for i, row in enumerate(x):  # the outputs depend on min_speed only
        t, p = divmod(i, len(names) + 1)
        rows.append({"variant": f"morris_{t}_{p}", "trajectory": t, "point": p,
                     **dict(zip(names, row)), "verified_rate": 1.0,
                     "median_cot": 0.1 * row[names.index("min_speed")]})
    design = pd.DataFrame(rows)
    from analysis import sensitivity_stats

    saved = sensitivity_stats._design
    try:
        sensitivity_stats._design = lambda records: design
        table = sensitivity.morris_table(pd.DataFrame())
    finally:
        sensitivity_stats._design = saved
    cot = table[table["output"] == "median_cot"].set_index("knob")
    assert cot["mu_star"].idxmax() == "min_speed" and cot.loc["log10_reg", "mu_star"] == 0.0


def test_a_perturbed_variant_of_an_earlier_variant_runs_and_is_analysed(tmp_path):
    variants = ("sweep.variants=[{name:default,overrides:[]},"
                "{name:near,overrides:['guess=perturbed',"
                f"'guess.source={tmp_path}/sens/default','guess.noise=0.02']}}]")
    cmd = [sys.executable, "-m", "pipeline.run", *SMALL, "sweep.seeds=2", "sweep.n_jobs=1",
           f"paths.runs={tmp_path}", "sweep.name=sens", variants]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600,
                         env={**os.environ, "HTO_PROGRESS": "0"})
    assert out.returncode == 0, out.stderr[-3000:]
    files = sensitivity.write_sensitivity(tmp_path / "sens", tmp_path / "report")
    table = pd.read_csv(files["factors"]).set_index("variant")
    assert table.loc["default", "verified"] >= 1
    # started next to the default's best gait, the perturbed seeds find it again, fast
    assert table.loc["near", "verified"] == 2
    assert abs(table.loc["near", "best_cot"] / table.loc["default", "best_cot"] - 1) < 0.01
    assert table.loc["near", "median_iterations"] < table.loc["default", "median_iterations"]
    from pipeline.store import load_records

    recs = load_records(tmp_path / "sens" / "near")
    assert recs["guess_source"].str.startswith(f"{tmp_path}/sens/default:flat:seed=").all()


def test_a_missing_perturbation_source_fails_before_any_solve(tmp_path):
    with pytest.raises(ConfigError, match=r"sweep.variants\[near\].*guess.source"):
        compose_variants(["paths.runs=" + str(tmp_path), *SMALL], [
            {"name": "near", "overrides": ["guess=perturbed", f"guess.source={tmp_path}/none"]}])
