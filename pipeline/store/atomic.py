"""Crash-safe file I/O: atomic Parquet and byte writes, SHA-256 digests, reading one file.

Every file is written atomically: a dot-named temporary file in the same directory,
``fsync``, then ``os.replace``. A ``kill -9`` at any moment therefore leaves either the
old file, the new file or an ignored dot-file.
"""
from __future__ import annotations

import hashlib
import os
import uuid
from pathlib import Path
from typing import BinaryIO, Callable, List

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq


def fsync_dir(directory: Path) -> None:
    """Make a rename in ``directory`` durable (best effort)."""
    # A power cut after os.replace could otherwise lose the directory entry. Not
    # supported on every platform: best effort.
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_table(table: pa.Table, path: Path, compression: str = "snappy") -> str:
    """Write ``table`` to ``path`` atomically; return the file's SHA-256 (hex).

    The temporary file is a dot-file in the destination directory: the loader ignores
    dot-files, and ``os.replace`` is atomic only within one file system.
    """
    return _atomic(path, lambda fh: pq.write_table(table, fh, compression=compression))


def write_bytes(payload: bytes, path: Path) -> str:
    """Write ``payload`` (exact bytes) to ``path`` atomically; return its SHA-256 (hex)."""
    return _atomic(path, lambda fh: fh.write(payload))


def _atomic(path: Path, write: Callable[[BinaryIO], object]) -> str:
    """Run ``write`` on a temporary dot-file, ``fsync``, rename it to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    # pid for humans inspecting leftovers, a random token so threads never collide
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}")
    try:
        with open(tmp, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        digest = sha256(tmp)
        os.replace(tmp, path)
    except BaseException:
        # an exception (not a kill) must not leave the temporary file behind
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass
        raise
    fsync_dir(path.parent)
    return digest


def sha256(path: Path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def read_table(path: Path) -> pa.Table:
    """Exactly one Parquet file (no Hive partition columns inferred from its path)."""
    # pyarrow's dataset reader would return ``terrain`` as a dictionary (pandas
    # categorical) column; ParquetFile reads this file only
    with pq.ParquetFile(path) as pf:
        return pf.read()


def to_frame(tables: List[pa.Table]) -> pd.DataFrame:
    """Concatenate tables (columns united) into one DataFrame."""
    # permissive: records of failed solves lack e.g. dt_* columns -> null (NaN) there;
    # an int column with such gaps becomes float64, as in any pandas concat
    table = pa.concat_tables(tables, promote_options="permissive")
    return table.to_pandas()
