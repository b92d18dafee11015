"""The stage cache (pipeline/store/stage_cache.py): a later stage computed once per start,
served to every solve whose first-stage solution is within the tolerance of that start
(a served polish against the computed one: tests/test_reference.py)."""
import numpy as np

from pipeline import store


def test_the_closest_start_within_the_tolerance_is_served(tmp_path):
    a, b = store.StageCache(tmp_path, "flat", 1e-6), store.StageCache(tmp_path, "flat", 1e-6)
    x = np.linspace(0.0, 1.0, 5)
    a.put(1, x, 3, "result of seed 3", "solution 3")
    a.put(1, x + 5e-7, 4, "result of seed 4", "solution 4")
    assert b.get(1, x + 1e-7) == (3, "result of seed 3", "solution 3")  # another worker's
    assert b.get(1, x + 4e-7)[0] == 4  # the closer start
    assert b.get(1, x + 2e-6) is None and b.get(2, x) is None  # too far; another stage
    assert b.get(1, x[:4]) is None  # another mesh
    assert store.StageCache(tmp_path, "ramp_up_0.1", 1e-6).get(1, x) is None  # per terrain
    (a.dir / ".5-1.key.npy.tmp-1-abc").write_bytes(b"half")  # an interrupted write: ignored
    assert b.get(1, x)[0] == 3


def test_the_study_summary_counts_the_served_polishes():
    import pandas as pd

    from pipeline.summary import study_lines

    recs = pd.DataFrame({"terrain": "flat", "seed": range(3), "verified": True,
                         "success": True, "status": "Solve_Succeeded", "cot": 0.0114,
                         "wall_s": [30.0, 9.0, 8.0], "polish_source": ["", "seed=0", "seed=0"]})
    assert study_lines(recs, ["flat"], 3)[0].endswith("polish served 2")
    assert "served" not in study_lines(recs.drop(columns="polish_source"), ["flat"], 3)[0]
