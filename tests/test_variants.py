"""Variants as data: named override sets of one experiment, one sub-run each, checked up front.

A real two-variant experiment on the reduced problem runs as a subprocess once per module
(:func:`speed_run`); the COT-against-speed analysis reads it back.
"""
import importlib.util
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline import store
from pipeline.compose import compose, compose_more
from pipeline.config import ConfigError
from pipeline.variants import compose_variants

from presets import SMALL

ROOT = Path(__file__).resolve().parent.parent
# speeds above the 0.5 m/s that the reduced problem's dt caps force anyway (step time
# <= 10 intervals x 40 ms = 0.4 s at the 0.2 m minimum step), so that the bound is active
TWO = "sweep.variants=[{name:v0.6,overrides:['formulation.min_speed=0.6']}," \
      "{name:v0.7,overrides:['formulation.min_speed=0.7']}]"


def _run(*args, timeout=600):
    cmd = [sys.executable, "-m", "pipeline.run", "experiment=speed", *SMALL, "sweep.seeds=2",
           "sweep.n_jobs=1", *args]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, "HTO_PROGRESS": "0"})


@pytest.fixture(scope="module")
def speed_run(tmp_path_factory):
    """(runs folder, first output) of a 2-variant speed experiment, 2 seeds each, flat."""
    runs = tmp_path_factory.mktemp("variants")
    out = _run(f"paths.runs={runs}", TWO)
    assert out.returncode == 0, out.stderr[-3000:]
    return runs, out


def test_each_variant_is_its_own_resumable_sub_run(speed_run):
    runs, out = speed_run
    root = runs / "speed"
    recs = {v: store.load_records(root / v) for v in ("v0.6", "v0.7")}
    for v, r in recs.items():
        assert sorted(r["seed"]) == [0, 1] and set(r["terrain"]) == {"flat"}
        assert set(r["variant"]) == {v}
        assert r["config_hash"].nunique() == 1
        assert f"[variant {1 if v == 'v0.6' else 2}/2] {v}:" in out.stdout
        # the bound was imposed: every converged gait walks at least that fast
        bound = float(v[1:])
        speeds = r.loc[r["status"] == "Solve_Succeeded", "speed"]
        assert (speeds >= bound - 1e-6).all(), speeds
    assert recs["v0.6"]["config_hash"].iloc[0] != recs["v0.7"]["config_hash"].iloc[0]
    assert not (root / "records").exists()  # the experiment's folder holds sub-runs only
    stamps = {v: dict(zip(r["seed"], r["finished_at"])) for v, r in recs.items()}
    again = _run(f"paths.runs={runs}", TWO)
    assert again.returncode == 0, again.stderr[-2000:]
    assert again.stdout.count("all 2 seeds already stored") == 2
    for v, r in stamps.items():  # skipped, not recomputed
        assert dict(zip(*[store.load_records(root / v)[c] for c in ("seed", "finished_at")])) == r


def test_a_changed_variant_is_refused_before_any_solve(speed_run):
    """The one-configuration rule holds per sub-run, and is checked before the first solve."""
    runs, _ = speed_run
    changed = TWO.replace("min_speed=0.7", "min_speed=0.75")
    before = sorted((runs / "speed").rglob("*.parquet"))
    out = _run(f"paths.runs={runs}", "sweep.seeds=3", changed, timeout=120)
    assert out.returncode == 2
    assert "sweep.variants[v0.7]" in out.stderr and "another configuration" in out.stderr
    assert sorted((runs / "speed").rglob("*.parquet")) == before  # v0.6's seed 2 not solved


@pytest.mark.parametrize("bad, words", [
    ("formulation.min_speed=-1", "formulation.min_speed"),
    ("formulation.no_such_key=1", "formulation.no_such_key"),
    ("nodes=[7,8,7,3]", "odd node count"),
])
def test_a_bad_variant_fails_before_any_solve(tmp_path, bad, words):
    variants = ("sweep.variants=[{name:good,overrides:['formulation.min_speed=0.6']},"
                f"{{name:broken,overrides:['{bad}']}}]")
    out = _run(f"paths.runs={tmp_path}", variants, timeout=120)
    assert out.returncode == 2, out.stderr[-2000:]
    assert "sweep.variants[broken]" in out.stderr and words in out.stderr, out.stderr[-2000:]
    assert not list(tmp_path.rglob("*.parquet"))


@pytest.mark.parametrize("variants, words", [
    ([{"name": "a/b", "overrides": []}], "sweep.variants[0]"),
    ([{"name": "records", "overrides": []}], "sweep.variants[0]"),
    ([{"name": "a", "overrides": "formulation.d_min=0.3"}], "sweep.variants[0]"),
    ([{"name": "a", "override": []}], "sweep.variants[0]"),
    ([{"name": "a", "overrides": []}, {"name": "a", "overrides": []}], "names repeat"),
    ([{"name": "a", "overrides": ["sweep.name=elsewhere"]}], "sweep.variants[a]"),
    ([], "no variants"),
])
def test_variant_specs_are_checked(tmp_path, variants, words):
    with pytest.raises(ConfigError, match=re.escape(words)):
        compose_variants(SMALL + [f"paths.runs={tmp_path}"], variants)


def test_speed_experiment_is_seven_speeds_on_flat_ground():
    base, variants = compose_variants(["experiment=speed"])
    assert base.sweep.name == "speed" and base.sweep.seeds >= 20
    assert list(base.sweep.terrains) == ["flat"] and base.nodes is None
    speeds = [v.cfg.formulation.min_speed for v in variants]
    assert speeds == [0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0]
    assert [v.name for v in variants] == [f"v{s:.2f}" for s in speeds]
    assert all(v.cfg.sweep.variants == [] for v in variants)  # each one plain sweep
    # nothing but the speed bound differs from the defaults
    plain = compose([])
    assert variants[2].cfg.formulation == plain.formulation


def test_run_refuses_a_config_with_variants(tmp_path):
    from pipeline.run import run

    cfg = compose(SMALL + [f"paths.runs={tmp_path}", TWO])
    with pytest.raises(ConfigError, match="sweep.variants"):
        run(cfg, progress=False)
    assert not list(tmp_path.rglob("*.parquet"))


# ------------------------------------------------------------------ COT against speed
def test_speed_analysis_reads_the_sub_runs(speed_run, tmp_path):
    from analysis import speed

    runs, _ = speed_run
    assert speed.main(["--run", str(runs / "speed"), "--out", str(tmp_path)]) == 0
    for name in ("cot_speed.png", "cot_speed.pdf", "cot_speed.md", "cot_speed.csv"):
        assert (tmp_path / name).stat().st_size > 0
    table = pd.read_csv(tmp_path / "cot_speed.csv")
    assert list(table["min_speed"]) == [0.6, 0.7]
    # the same numbers computed directly from the records
    for _, row in table.iterrows():
        recs = store.load_records(runs / "speed" / row["variant"])
        ok = recs[recs["verified"].astype(bool)]
        assert row["seeds"] == len(recs) == 2 and row["verified"] == len(ok)
        if len(ok):
            assert row["best_cot"] == pytest.approx(ok["cot"].min())
            assert row["median_cot"] == pytest.approx(ok["cot"].median())
            assert row["median_speed"] == pytest.approx(ok["speed"].median())
            assert row["median_step_length"] == pytest.approx(ok["step_length"].median())
            assert row["median_speed"] >= row["min_speed"] - 1e-6
        else:
            assert math.isnan(row["best_cot"])
    md = (tmp_path / "cot_speed.md").read_text()
    assert "| flat | v0.6 | 0.60 |" in md and "verified/seeds" in md


def test_speed_table_keeps_unverified_solves_out_of_the_cot():
    from analysis.speed import speed_table, to_markdown

    recs = pd.DataFrame({
        "terrain": "flat", "variant": ["a"] * 3 + ["b"] * 2, "seed": [0, 1, 2, 0, 1],
        "min_speed": [0.3] * 3 + [0.5] * 2, "verified": [True, True, False, False, False],
        "cot": [0.2, 0.4, 0.01, 0.05, 0.06], "speed": [0.3, 0.31, 0.3, 0.5, 0.5],
        "step_time": [0.5, 0.6, 0.1, 0.4, 0.4], "step_length": [0.15, 0.2, 0.1, 0.2, 0.2]})
    t = speed_table(recs).set_index("variant")
    assert t.loc["a", "verified"] == 2 and t.loc["a", "seeds"] == 3
    assert t.loc["a", "best_cot"] == 0.2 and t.loc["a", "median_cot"] == pytest.approx(0.3)
    assert t.loc["a", "median_step_time"] == pytest.approx(0.55)
    assert t.loc["b", "verified"] == 0 and np.isnan(t.loc["b", "best_cot"])
    assert "| 0/2 | – | – |" in to_markdown(speed_table(recs))
    assert np.isnan(t.loc["a", "stage1_cot_median"]) and pd.isna(t.loc["a", "n_polished"])
    # a polished experiment: stage 1's median over the verified solves, polishes kept
    recs["stage1_cot"] = [0.5, 0.7, 0.02, 0.1, 0.1]
    recs["polish_status"] = ["polished", "failed: Maximum_Iterations_Exceeded", "polished",
                             "polished", "off"]
    t = speed_table(recs).set_index("variant")
    assert t.loc["a", "stage1_cot_median"] == pytest.approx(0.6)  # 0.02 is not verified
    # the polished median: verified and polished (seed 0 only: seed 1 kept stage 1)
    from analysis.common import polish_summary
    a = recs[recs["variant"] == "a"]
    assert polish_summary(a, a["verified"])["polished_cot_median"] == pytest.approx(0.2)
    b = recs[recs["variant"] == "b"]
    assert np.isnan(polish_summary(b, b["verified"])["polished_cot_median"])  # none verified
    assert t.loc["a", "n_polished"] == 2 and t.loc["b", "n_polished"] == 1
    assert "| 0.3000 | 0.6000 | 2 |" in to_markdown(speed_table(recs))


# ------------------------------------------------------------------ mesh convergence
def _mesh():
    spec = importlib.util.spec_from_file_location("bench_mesh", ROOT / "bench" / "mesh.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_mesh_levels_halve_and_double_the_intervals():
    levels = _mesh().node_levels([21, 21, 21, 5], [0.5, 1, 2])
    assert levels == {"x0.5": [11, 11, 11, 3], "x1": [21, 21, 21, 5], "x2": [41, 41, 41, 9]}
    # at least one interval per domain, always odd
    assert _mesh().node_levels([7, 3], [0.25]) == {"x0.25": [3, 3]}


def test_mesh_needs_duration_bounds(tmp_path, capsys):
    code = _mesh().main(["--terrains", "flat", "--seeds", "1", "--out", str(tmp_path / "m.json"),
                         f"paths.runs={tmp_path}", "formulation.duration_bounds=null",
                         "formulation.domain_duration_bounds={}"])
    assert code == 2 and "duration" in capsys.readouterr().err
    assert not list(tmp_path.rglob("*.parquet"))


@pytest.mark.parametrize("extra", [
    ["formulation.min_speed=0.7", "solver.mu_init=0.1", "guess.u=[-20,20]"],  # values only
    ["guess=smooth", "formulation.d_min=0.25"],  # a config group: composed in full
])
def test_a_variant_composed_on_its_experiment_equals_a_full_composition(extra):
    """compose_more applies value overrides to the experiment's composed config (Hydra's
    own last step) instead of composing again: the same config either way."""
    base = ["experiment=speed", *SMALL]
    assert compose_more(base, extra) == compose([*base, *extra])


@pytest.mark.parametrize("extra, key", [(["formulation.nope=1"], "formulation.nope"),
                                        (["formulation.min_speed=fast"], "min_speed")])
def test_a_bad_variant_value_fails_naming_the_key(extra, key):
    with pytest.raises(ConfigError, match=re.escape(key)):
        compose_variants(["experiment=speed", *SMALL],
                         [{"name": "bad", "overrides": extra}])
