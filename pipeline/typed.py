"""Typed replacement of a dataclass's fields: overrides given as plain data (a stage's or
a terrain's keys) applied to a config group, each value converted and checked by OmegaConf
against its field's type."""
from __future__ import annotations

import dataclasses
import functools
import typing
from typing import Any, Dict

from omegaconf import MISSING, OmegaConf

from pipeline.enums import ConfigError


def replace_typed(obj: Any, extra: Dict[str, Any]) -> Any:
    """The dataclass ``obj`` with the keys of ``extra`` replaced, each converted and checked
    by OmegaConf against its field's type (raises naming the key).

    Only the replaced fields go through OmegaConf (a schema of just those fields, cached):
    a structured copy of the whole group took 6x as long, and stage resolution does this
    several times per composed config."""
    cls = type(obj)
    unknown = [k for k in extra if k not in _field_types(cls)]
    if unknown:
        raise ConfigError(f"Key '{unknown[0]}' not in '{cls.__name__}'")
    keys = tuple(sorted(extra))
    typed = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(_fields_schema(cls, keys)),
                                                dict(extra)))
    return dataclasses.replace(obj, **{k: getattr(typed, k) for k in keys})


@functools.lru_cache(maxsize=None)
def _field_types(cls: type) -> Dict[str, Any]:
    return typing.get_type_hints(cls)


@functools.lru_cache(maxsize=None)
def _fields_schema(cls: type, keys: tuple) -> type:
    """A dataclass named like ``cls`` holding only its fields ``keys``, all required."""
    types = _field_types(cls)
    return dataclasses.make_dataclass(cls.__name__, [(k, types[k], dataclasses.field(default=MISSING))
                                                     for k in keys])
