"""The config hash: the text it hashes is OmegaConf's YAML of the structured config.

:func:`pipeline.provenance.solve_config_yaml` builds that text without OmegaConf's structured
conversion (20x faster). Every stored record's ``config_hash`` depends on the text byte for
byte, so it is compared with OmegaConf's own on configs of every kind.
"""
import dataclasses

import yaml
from omegaconf import OmegaConf

from pipeline.compose import compose
from pipeline.enums import ContactMode
from pipeline.provenance import UNHASHED_KEYS, config_hash, solve_config_yaml
from pipeline.variants import terrains_of


def _omegaconf_yaml(cfg) -> str:
    node = OmegaConf.to_container(OmegaConf.structured(cfg), enum_to_str=True)
    for key in UNHASHED_KEYS:
        node.pop(key, None)
    return OmegaConf.to_yaml(OmegaConf.create(node), sort_keys=True)


def _configs():
    table2 = compose(["experiment=table2"])
    yield from (dataclasses.replace(table2, terrain=t) for t in terrains_of(table2))
    for overrides in ([], ["formulation=paper"], ["experiment=smoke"], ["nodes=[41,41,41,9]"],
                      ["experiment=fidelity"], ["formulation.min_speed=null", "robot.torque_rise_time=0.05"]):
        yield compose(overrides)
    for experiment in ("sensitivity", "speed"):  # every 8th variant (48 and 7 of them)
        variants = compose([f"experiment={experiment}"]).sweep.variants
        for variant in variants[::8]:
            yield compose([f"experiment={experiment}", *variant["overrides"]])
    cfg = compose([])  # values set in Python, not by OmegaConf: an int in a float field
    form = dataclasses.replace(cfg.formulation, d_min=1, per_terrain={"flat": {"w": 2}})
    yield dataclasses.replace(cfg, formulation=form)


def test_the_hashed_text_is_omegaconfs():
    seen = set()
    for cfg in _configs():
        text = solve_config_yaml(cfg)
        assert text == _omegaconf_yaml(cfg)
        seen.add(config_hash(cfg))
    assert len(seen) >= 15  # the configs differ: the comparison covers more than one case


def test_an_int_in_a_float_field_hashes_as_the_float():
    cfg = compose([])
    as_int = dataclasses.replace(cfg, formulation=dataclasses.replace(cfg.formulation, d_min=1))
    as_float = dataclasses.replace(cfg,
                                   formulation=dataclasses.replace(cfg.formulation, d_min=1.0))
    assert config_hash(as_int) == config_hash(as_float)
    assert "d_min: 1.0" in solve_config_yaml(as_int)


def test_enums_are_written_by_name():
    text = solve_config_yaml(compose([]))
    assert ContactMode.active.name in text and "ContactMode" not in text
    assert not set(UNHASHED_KEYS) & set(yaml.safe_load(text))  # nor the unhashed keys
