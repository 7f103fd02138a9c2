"""Chunk parts on disk: one Parquet file per finished chunk, tagged with the digest of its inputs.

A rerun reads every part whose tag matches (resume) and recomputes the rest; a changed input
changes the digest, so stale parts are never reused. Every file is written atomically.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from ..io.atomic import atomic_path
from ..io.json_io import dumps, json_ready

__all__ = ["META_KEY", "digest", "write_parquet", "write_part", "read_part"]

META_KEY = b"decoupled_rrr.sweep"
"""Parquet schema-metadata key of the sweep's JSON tag."""


def digest(*parts) -> str:
    """SHA-256 (hex) of arrays (dtype, shape and bytes) and JSON-ready values, in order."""
    h = hashlib.sha256()
    for p in parts:
        if isinstance(p, np.ndarray):
            h.update(str(p.dtype).encode() + str(p.shape).encode())
            h.update(np.ascontiguousarray(p).tobytes())
        else:
            h.update(json.dumps(p, sort_keys=True, default=str).encode())
        h.update(b"\x00")
    return h.hexdigest()


def write_parquet(path: Path, table, meta: dict | None = None) -> None:
    """Write a pyarrow Table atomically, with ``meta`` as its JSON tag under :data:`META_KEY`."""
    import pyarrow.parquet as pq

    if meta is not None:
        table = table.replace_schema_metadata({META_KEY: dumps(meta, sort_keys=True).encode()})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)


def write_part(path: Path, columns: dict, meta: dict) -> None:
    """One chunk's columns (equal-length arrays or lists) as a Parquet part tagged with ``meta``."""
    import pyarrow as pa

    write_parquet(path, pa.table({k: columns[k] for k in columns}), meta)


def read_part(path: Path, meta: dict, n_rows: int, columns) -> dict | None:
    """The part's columns if it exists, is readable and was written for ``meta``; else None."""
    import pyarrow.parquet as pq

    if not path.is_file():
        return None
    try:
        table = pq.read_table(path)
        found = json.loads((table.schema.metadata or {}).get(META_KEY, b"null"))
    except Exception:  # noqa: BLE001 - any unreadable part is recomputed
        return None
    if found != json_ready(meta) or table.num_rows != n_rows:
        return None
    if any(c not in table.column_names for c in columns):
        return None
    return {c: table.column(c).to_numpy(zero_copy_only=False) for c in columns}
