"""The runner's study summary: what a run folder holds over every run, its time, what is left."""
import pandas as pd
import pytest

from pipeline.summary import busy_seconds, study_lines


def _t(minute: float) -> str:
    return (pd.Timestamp("2026-12-18T10:00:00+00:00") + pd.Timedelta(minutes=minute)).isoformat()


def test_busy_time_is_the_union_of_the_solve_intervals():
    # two workers overlapping (0-10, 5-12), a gap of a day, one more solve (0-3); a failure
    # record without a start time is left out
    start = [_t(0), _t(5), _t(1440), ""]
    end = [_t(10), _t(12), _t(1443), _t(2000)]
    assert busy_seconds(pd.Series(start), pd.Series(end)) == pytest.approx((12 + 3) * 60)
    assert busy_seconds(pd.Series([], dtype=str), pd.Series([], dtype=str)) == 0.0


def test_study_lines_count_every_stored_seed_and_estimate_the_rest():
    # flat: seeds 0-3 in two parallel pairs of 60 s (busy 120 s for 240 s of solving, x2);
    # seed 3 not verified; seed 9 lies beyond sweep.seeds=4 and is not counted
    rec = pd.DataFrame({
        "terrain": ["flat"] * 5, "seed": [0, 1, 2, 3, 9],
        "verified": [True, True, True, False, True], "cot": [0.02, 0.01, 0.03, 0.001, 0.0],
        "wall_s": [60.0, 60.0, 60.0, 60.0, 60.0],
        "started_at": [_t(0), _t(0), _t(1), _t(1), _t(9)],
        "finished_at": [_t(1), _t(1), _t(2), _t(2), _t(10)]})
    lines = study_lines(rec, ["flat", "stair_up"], seeds=4)
    assert lines[0].split()[:5] == ["flat", "stored", "4/4", "verified", "3"]
    assert "best COT  0.0100" in lines[0] and "median solve   60.0 s" in lines[0]
    assert lines[1].split()[:5] == ["stair_up", "stored", "0/4", "verified", "0"]
    assert "median solve      - s" in lines[1]
    # stair_up's 4 seeds at flat's 60 s median, 2 at a time: 2 minutes to go
    assert "stored    4/8    verified    3" in lines[2]
    assert "workers busy 0.03 h (x2.0); 4 to go: about 0.0 h" in lines[2]
    # 64 seeds: seed 9 counts too (busy 3 min for 5 min of solving); 123 x 60 s / (5 / 3)
    total = study_lines(rec, ["flat", "stair_up"], seeds=64)[2]
    assert "stored    5/128" in total and total.endswith("123 to go: about 1.2 h at this pace")
