"""The generated config reference (docs/config.md): up to date, complete, every key explained.

The schema's comments are the one home of each key's unit and meaning: a new field without
a comment fails here, and so does a schema change without ``make config-reference``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional

import pytest

from pipeline import reference
from pipeline.compose import compose
from pipeline.config import Config
from pipeline.enums import RowPolicy


def test_committed_page_is_up_to_date():
    diff = reference.check(reference.DEFAULT_OUT)
    assert not diff, ("docs/config.md is out of date; run `make config-reference`:\n"
                      + "\n".join(diff[:40]))


def test_every_schema_leaf_key_is_on_the_page():
    text = reference.DEFAULT_OUT.read_text(encoding="utf-8")
    missing = [k for k in reference.leaf_keys(Config) if f"| `{k}` |" not in text]
    assert not missing, f"keys not in docs/config.md: {missing}"


def test_every_key_has_a_meaning():
    """Each field of the schema has a comment with a meaning (``# <unit>, <meaning>``)."""
    bare = [e.key for e in reference.entries(Config)
            if not reference.describe(e.owner, e.field.name)[1]]
    assert not bare, f"schema fields without a meaning comment in pipeline/config.py: {bare}"


def test_leaf_keys_of_the_composed_default_are_the_schemas():
    keys = reference.leaf_keys(compose([]))
    assert keys == reference.leaf_keys(Config)
    assert len(keys) == len(set(keys))
    assert {"formulation.min_speed", "robot.torso.mass_frac", "schedule.domains[].nodes",
            "formulation.per_terrain", "seed"} <= set(keys)


def test_check_fails_on_a_stale_page(tmp_path, capsys):
    stale = tmp_path / "config.md"
    stale.write_text("# Configuration reference\n\nold\n", encoding="utf-8")
    assert reference.main(["--check", "--out", str(stale)]) == 1
    assert "out of date" in capsys.readouterr().err
    assert reference.main(["--out", str(stale)]) == 0
    assert reference.main(["--check", "--out", str(stale)]) == 0


@pytest.mark.parametrize("comment, unit, meaning", [
    ("m, swing clearance height", "m", "swing clearance height"),
    ("m/s^2, |J qddot| <= band", "m/s^2", "|J qddot| <= band"),
    ("x m g, normal forces", "x m g", "normal forces"),
    ("rad/s, m/s, each qdot", "rad/s, m/s", "each qdot"),
    ("N m", "N m", ""),
    ("-, segment mass / body mass", "-", "segment mass / body mass"),
    ("alpha, rad; positive = upslope", "rad", "alpha: positive = upslope"),
    ("s per HS interval", "s", "s per HS interval"),
    ("replicate index of a single solve", "", "replicate index of a single solve"),
    ("loky (one machine), dask, sequential", "", "loky (one machine), dask, sequential"),
])
def test_split_unit(comment, unit, meaning):
    assert reference.split_unit(comment) == (unit, meaning)


@dataclass
class _Inner:
    depth: float = 0.5  # m, how deep
    flag: bool = True


@dataclass
class _Item:
    # -, a block comment above,
    # over two lines
    weight: float = 2.0
    name: str = ""  # a trailing one


@dataclass
class _Toy:
    inner: _Inner = field(default_factory=_Inner)

    items: List[_Item] = field(default_factory=list)  # not one key: walked as items[]
    table: Dict[str, List[float]] = field(default_factory=lambda: {"a": [1.0, 2.0]})
    policy: Optional[RowPolicy] = RowPolicy.none  # s, a unit
    bounds: List[float] = field(
        default_factory=lambda: [0.0, float("inf")])  # s, on a continuation line


def test_walk_and_comments_of_any_schema():
    """Not today's fields: nested, lists of dataclasses, blocks, continuation lines."""
    assert reference.leaf_keys(_Toy) == ["inner.depth", "inner.flag", "items[].weight",
                                         "items[].name", "table", "policy", "bounds"]
    found = {e.key: reference.describe(e.owner, e.field.name) for e in reference.entries(_Toy)}
    assert found["inner.depth"] == ("m", "how deep")
    assert found["inner.flag"] == ("", "")
    assert found["items[].weight"] == ("-", "a block comment above, over two lines")
    assert found["items[].name"] == ("", "a trailing one")
    assert found["policy"] == ("s", "a unit")
    assert found["bounds"] == ("s", "on a continuation line")


def test_format_value():
    fmt = reference.format_value
    assert [fmt(v) for v in (None, True, 1e-5, 0.5, float("inf"), 600.0, RowPolicy.none, "")] \
        == ["null", "true", "1e-5", "0.5", ".inf", "600.0", "none", '""']
    assert fmt([0.0, float("inf")]) == "[0.0, .inf]"
    assert fmt({"A": "B", "n": [1, 2]}) == "{A: B, n: [1, 2]}"
