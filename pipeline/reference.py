"""The config reference (every key, its default, unit and meaning) generated into ``docs/``.

``python -m pipeline.reference`` (``make config-reference``) writes ``docs/config.md`` (or
``--out``); ``--check`` exits 1 with a diff summary if that file differs from what would be
generated; ``--count`` prints the number of leaf keys of the composed default config.

key
    The schema's dataclasses (:class:`pipeline.config.Config`) walked recursively: nested ones
    dotted (``robot.torso.mass_frac``), a list of dataclasses once with ``[]``
    (``schedule.domains[].nodes``); a dict, a list of scalars, a scalar: one leaf key each.
default
    The composed default configuration (``pipeline.compose.compose([])``: ``conf/config.yaml``
    with its default group options), what a run uses; an entry of a list of dataclasses: its
    type's field default. Floats compact, ``null``, ``.inf``, enums by name, lists inline; a
    long dict as its keys, with the YAML file that sets it.
unit, meaning
    The schema's source comments (:mod:`tokenize`, :mod:`ast`): the comment block directly
    above a field (no blank line between), then the comment at the end of its line(s). An
    enum's allowed values are appended. Field docstrings are not used.

Convention: ``# <unit>, <meaning>`` or ``# <meaning>`` (no unit: the column stays empty)::

    slope: float = 0.0  # rad, positive = upslope in walking direction
    lam_n: List[float] = ...  # x m g, normal forces
    friction: float = 0.6  # Coulomb coefficient mu

The unit is the short token before the first ``,`` or ``;``: ``m``, ``s``, ``rad``, ``m/s``,
``m/s^2``, ``N m``, ``x m g`` (a multiple of), ``-`` (dimensionless), ``x`` (a factor);
consecutive units are one (``rad/s, m/s, each qdot``). Tolerated: ``<symbol>, <unit>;
<meaning>`` (``alpha, rad; ...``) and a unit that starts the meaning (``s per HS interval``).
Every field needs a meaning: ``tests/test_config_reference.py`` fails on one without.
"""
from __future__ import annotations

import argparse
import ast
import dataclasses
import difflib
import enum
import functools
import inspect
import io
import math
import os
import re
import sys
import tokenize
import typing
from pathlib import Path
from typing import Any, Dict, Iterator, List, NamedTuple, Optional, Tuple

from omegaconf import OmegaConf

from pipeline.compose import compose
from pipeline.config import CONF_DIR, Config

ROOT = CONF_DIR.parent
DEFAULT_OUT = ROOT / "docs" / "config.md"
TOP_LEVEL = "top level"  # the section of Config's own scalar keys
LONG_VALUE = 60  # characters: a longer dict (list) default is summarised
_ABSENT = object()  # no composed value: an entry of a list of dataclasses

_ATOM = r"(?:kg|rad|deg|Hz|mm|cm|ms|m|s|N|W|J|g)(?:\^-?\d+)?"
_UNIT = rf"(?:x\s+)?(?:1/)?{_ATOM}(?:\s*[/ *]\s*{_ATOM})*"
_BARE_UNITS = ("-", "x", "%")
_SKIP_COMMENT = re.compile(r"^(?:-{3,}|={3,}|noqa\b|type:|pragma\b|long:)")


class Entry(NamedTuple):
    """One leaf key: its dotted name, the dataclass and field that declare it, its value."""

    key: str
    owner: type
    field: dataclasses.Field
    hint: Any
    value: Any  # the composed value, or _ABSENT


# ---- Comments of the schema's source ------------------------------------------------------
def is_unit(text: str) -> bool:
    """Whether ``text`` is a unit token (``m``, ``N m``, ``m/s^2``, ``x m g``, ``-``)."""
    text = text.strip()
    return text in _BARE_UNITS or re.fullmatch(_UNIT, text) is not None


def split_unit(comment: str) -> Tuple[str, str]:
    """(unit, meaning) of one comment written as the module docstring's convention says."""
    text = " ".join(comment.split())
    units, rest = [], text
    while rest:
        match = re.match(r"([^,;]+?)\s*[,;]\s+", rest)
        head = match.group(1) if match else rest
        if not is_unit(head):
            break
        units.append(head.strip())
        rest = rest[match.end():] if match else ""
    if units:
        return ", ".join(units), rest.strip()
    symbol = re.match(r"(\w{1,8})\s*,\s+([^,;]+?)\s*[,;]\s+", text)
    if symbol and is_unit(symbol.group(2)) and symbol.group(2) not in _BARE_UNITS:
        return symbol.group(2), f"{symbol.group(1)}: {text[symbol.end():]}"
    lead = re.match(rf"({_UNIT})\s+(?=[a-z(])", text)
    if lead:
        return lead.group(1), text
    return "", text


def _comments(source: str) -> Tuple[Dict[int, str], Dict[int, str]]:
    """Line -> text of the full-line comments and of the trailing comments of ``source``."""
    alone, trailing = {}, {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        text = tok.string.lstrip("#").strip()
        if tok.type == tokenize.COMMENT and not _SKIP_COMMENT.match(text):
            (alone if tok.line.strip().startswith("#") else trailing)[tok.start[0]] = text
    return alone, trailing


@functools.lru_cache(maxsize=None)
def field_comments(path: str) -> Dict[Tuple[str, str], Tuple[str, str]]:
    """(class, field) -> (comment block above, trailing comment) of every class in ``path``."""
    source = Path(path).read_text(encoding="utf-8")
    lines = source.splitlines()
    alone, trailing = _comments(source)
    out = {}
    for cls in (n for n in ast.walk(ast.parse(source)) if isinstance(n, ast.ClassDef)):
        for node in cls.body:
            if not (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)):
                continue
            above, line = [], node.lineno - 1
            while line >= 1 and lines[line - 1].strip().startswith("#"):
                if line in alone:
                    above.insert(0, alone[line])
                line -= 1
            after = [trailing[k] for k in range(node.lineno, node.end_lineno + 1) if k in trailing]
            out[(cls.name, node.target.id)] = (" ".join(above), " ".join(after))
    return out


def describe(owner: type, name: str) -> Tuple[str, str]:
    """(unit, meaning) of field ``name`` of dataclass ``owner``, from its source's comments."""
    for cls in owner.__mro__:
        try:
            path = inspect.getsourcefile(cls)
        except TypeError:
            continue
        block, tail = field_comments(path).get((cls.__name__, name), ("", ""))
        if block or tail:
            (u1, m1), (u2, m2) = split_unit(block), split_unit(tail)
            return u1 or u2, " ".join(m for m in (m1, m2) if m)
    return "", ""


# ---- Walking the schema -------------------------------------------------------------------
def _strip_optional(hint: Any) -> Any:
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    optional = typing.get_origin(hint) is typing.Union and len(args) == 1
    return args[0] if optional else hint


def _dataclass(hint: Any) -> Optional[type]:
    hint = _strip_optional(hint)
    return hint if isinstance(hint, type) and dataclasses.is_dataclass(hint) else None


def _hints(cls: type) -> Dict[str, Any]:
    try:
        return typing.get_type_hints(cls)
    except Exception:  # a name the schema imports for type checking only: the raw annotation
        return {f.name: f.type for f in dataclasses.fields(cls)}


def _type_default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    return _ABSENT if f.default_factory is dataclasses.MISSING else f.default_factory()


def entries(cls: type, value: Any = _ABSENT, prefix: str = "") -> Iterator[Entry]:
    """Every leaf key of dataclass ``cls`` (with its value in the instance ``value``, if given)."""
    hints = _hints(cls)
    for f in dataclasses.fields(cls):
        hint = hints.get(f.name, f.type)
        sub = _ABSENT if value is _ABSENT or value is None else getattr(value, f.name)
        inner = typing.get_args(_strip_optional(hint))
        if _dataclass(hint):
            yield from entries(_dataclass(hint), sub, f"{prefix}{f.name}.")
        elif typing.get_origin(_strip_optional(hint)) is list and inner and _dataclass(inner[0]):
            yield from entries(_dataclass(inner[0]), _ABSENT, f"{prefix}{f.name}[].")
        else:
            yield Entry(prefix + f.name, cls, f, hint, sub)


def leaf_keys(cfg: Any) -> List[str]:
    """The dotted leaf keys of a config (a :class:`Config` or any schema dataclass, or its type).

    Nested dataclasses count by their fields, a list of dataclasses once by its entry type's
    fields (``schedule.domains[].nodes``), a dict or a list of scalars as one key.
    """
    cls = cfg if isinstance(cfg, type) else type(cfg)
    return [e.key for e in entries(cls, _ABSENT if cfg is cls else cfg)]


# ---- Values -------------------------------------------------------------------------------
def format_value(value: Any) -> str:
    """A default as YAML would spell it, compactly: ``null``, ``.inf``, ``1e-5``, ``[a, b]``."""
    if value is None or isinstance(value, bool):
        return {None: "null", True: "true", False: "false"}[value]
    if isinstance(value, enum.Enum):
        return value.name
    if isinstance(value, float):
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        return re.sub(r"e([+-])0*(\d)", lambda m: "e" + m.group(1).strip("+") + m.group(2),
                      repr(value))
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {format_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return str(value) if str(value) else '""'


def _summary(value: Any) -> Optional[str]:
    """A long dict as its keys, a long list as its length (None: short enough to show)."""
    if len(format_value(value)) <= LONG_VALUE:
        return None
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: …" for k in value) + "}"
    listed = isinstance(value, (list, tuple))
    return f"[{format_value(value[0])}, …] ({len(value)} entries)" if listed else None


def _yaml_has(path: Path, dotted: str) -> bool:
    node = OmegaConf.load(path)
    for part in dotted.split("."):
        if not OmegaConf.is_dict(node) or part not in node:
            return False
        node = node[part]
    return True


def _source(group: str, key: str, choices: Dict[str, Any]) -> Optional[Path]:
    """The YAML file of the composed default that sets ``key`` (None: not told)."""
    option = choices.get(group)
    places = [(CONF_DIR / group / f"{option}.yaml", key.split(".", 1)[-1])] if option else []
    places.append((CONF_DIR / "config.yaml", key))
    return next((p for p, k in places if p.exists() and _yaml_has(p, k)), None)


# ---- The page -----------------------------------------------------------------------------
def default_choices() -> Dict[str, Any]:
    """Group -> option of the composed default (Hydra's ``runtime.choices``; not hydra/*)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = hydra_compose(config_name="config", return_hydra_config=True)
    return {k: v for k, v in cfg.hydra.runtime.choices.items() if "/" not in k}


def _cell(text: str) -> str:
    return " ".join(text.split()).replace("|", r"\|").replace("<", "&lt;")


def _link(path: Path, out_dir: Path) -> str:
    rel = os.path.relpath(path, out_dir).replace(os.sep, "/")
    return f"[{path.relative_to(ROOT).as_posix()}]({rel})"


def _allowed(hint: Any) -> str:
    hint = _strip_optional(hint)
    is_enum = isinstance(hint, type) and issubclass(hint, enum.Enum)
    return "one of " + ", ".join(f"`{m.name}`" for m in hint) if is_enum else ""


def _group(key: str) -> str:
    first = key.split(".")[0]
    return first if _dataclass(_hints(Config).get(first)) else TOP_LEVEL


def _default(e: Entry, choices: Dict[str, Any], out_dir: Path) -> str:
    value = e.value if e.value is not _ABSENT else _type_default(e.field)
    if value is _ABSENT:
        return "(required)"
    summary = _summary(value)
    if summary is None:
        return f"`{format_value(value)}`"
    src = _source(_group(e.key), e.key, choices)
    return f"`{summary}`" + (f" ({_link(src, out_dir)})" if src else "")


def _row(e: Entry, choices: Dict[str, Any], out_dir: Path) -> str:
    unit, meaning = describe(e.owner, e.field.name)
    allowed = _allowed(e.hint)
    meaning = f"{meaning}; {allowed}" if meaning and allowed else meaning or allowed
    cells = (f"`{e.key}`", _default(e, choices, out_dir), unit, meaning)
    return "| " + " | ".join(_cell(c) for c in cells) + " |"


def _intro(group: str, choices: Dict[str, Any], out_dir: Path) -> str:
    """The sentence under a group's heading: its schema class and where its values are set."""
    top = CONF_DIR / "config.yaml"
    if group == TOP_LEVEL:
        return f"`{Config.__name__}`'s own keys, set in {_link(top, out_dir)}."
    cls = _dataclass(_hints(Config)[group])
    doc = (cls.__dict__.get("__doc__") or "").strip()
    doc = "" if doc.startswith(cls.__name__ + "(") else " ".join(doc.split("\n\n")[0].split())
    text = f"`{cls.__name__}`" + (f": {doc}" if doc else ".")
    path = CONF_DIR / group / f"{choices.get(group)}.yaml"
    if choices.get(group) and path.exists():
        return text + f" Default option `{choices[group]}`: {_link(path, out_dir)}."
    return text + (f" Set in {_link(top, out_dir)}." if _yaml_has(top, group) else "")


def _list_notes(cfg: Config, keys: List[str]) -> List[str]:
    """One line per list of dataclasses: its rows show an entry's own defaults."""
    notes = []
    for key in dict.fromkeys(k.split("[]")[0] for k in keys if "[]." in k):
        value = functools.reduce(lambda o, part: getattr(o, part, None), key.split("."), cfg)
        names = [f"`{getattr(v, 'name', i)}`" for i, v in enumerate(value or [])]
        held = f"; the composed default holds {len(names)}: {', '.join(names)}" if names else ""
        notes.append(f"`{key}[]`: a list; its rows show the defaults of one entry{held}.")
    return notes


def _section(group: str, items: List[Entry], cfg: Config, choices: Dict[str, Any],
             out_dir: Path) -> List[str]:
    lines = [f"## {group}", "", _intro(group, choices, out_dir)]
    lines += ["", "| key | default | unit | meaning |", "|---|---|---|---|"]
    lines += [_row(e, choices, out_dir) for e in items]
    notes = _list_notes(cfg, [e.key for e in items])
    return lines + ([""] + notes if notes else []) + [""]


def render(cfg: Optional[Config] = None, choices: Optional[Dict[str, Any]] = None,
           out_dir: Path = DEFAULT_OUT.parent) -> str:
    """The Markdown page of the config reference (links relative to ``out_dir``)."""
    cfg = compose([]) if cfg is None else cfg
    choices = default_choices() if choices is None else choices
    groups: Dict[str, List[Entry]] = {}
    for e in entries(type(cfg), cfg):
        groups.setdefault(_group(e.key), []).append(e)
    count = sum(len(v) for v in groups.values())
    options = ", ".join(f"`{g}={choices[g]}`" for g in groups if choices.get(g))
    lines = [
        "# Configuration reference", "",
        "Generated by `python -m pipeline.reference` (`make config-reference`) from the schema",
        "`pipeline/config.py`: its keys, and each field's comment as unit and meaning. Do not edit",
        "it: `tests/test_config_reference.py` fails when this page is out of date. The defaults",
        "are the composed default configuration's (what a run uses): `conf/config.yaml` with",
        f"{options}. {count} leaf keys, each can be overridden on the command line",
        "(`formulation.min_speed=0.4`); config groups and experiments: "
        f"{_link(ROOT / 'docs' / 'usage.md', out_dir)}.", "",
        "Sections: " + " · ".join(f"[{g}](#{g.replace(' ', '-')})" for g in groups), ""]
    for group, items in groups.items():
        lines += _section(group, items, cfg, choices, out_dir)
    return "\n".join(lines).rstrip("\n") + "\n"


def check(out: Path = DEFAULT_OUT) -> List[str]:
    """The unified diff of ``out`` against the page generated now (empty: up to date)."""
    out = Path(out)
    have = out.read_text(encoding="utf-8") if out.exists() else ""
    want = render(out_dir=out.resolve().parent)
    return list(difflib.unified_diff(have.splitlines(), want.splitlines(), str(out),
                                     "generated", lineterm="", n=0))


def main(argv: Optional[List[str]] = None) -> int:
    """``python -m pipeline.reference [--check] [--count] [--out docs/config.md]``."""
    parser = argparse.ArgumentParser(prog="python -m pipeline.reference",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="the page to write")
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if --out differs from what would be generated")
    parser.add_argument("--count", action="store_true",
                        help="print the number of leaf keys of the composed default config")
    args = parser.parse_args(argv)
    if args.count:
        print(len(leaf_keys(compose([]))))
    elif args.check and (diff := check(args.out)):
        changed = sum(1 for d in diff if d[:1] in "+-" and d[:3] not in ("+++", "---"))
        print(f"{args.out} is out of date ({changed} lines differ); regenerate it with "
              f"python -m pipeline.reference --out {args.out}", file=sys.stderr)
        print("\n".join(diff[:40] + (["..."] if len(diff) > 40 else [])), file=sys.stderr)
        return 1
    elif args.check:
        print(f"{args.out} is up to date")
    else:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(render(out_dir=args.out.resolve().parent), encoding="utf-8")
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
