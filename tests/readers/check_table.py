#!/usr/bin/env python3
"""Independent check of a Parquet table written by aigd.

Reads PARQUET with pyarrow, DuckDB and Python polars, checks that all three see the same rows,
and that the columns, types and null counts match the column contract in SCHEMA_JSON, and
that a `timestamp` column is `t` to the microsecond.
Prints a JSON object with the columns (as lists) and the file's 'aigd' metadata; exits 1 with a
message on any mismatch.

usage: check_table.py PARQUET SCHEMA_JSON
"""
import json
import sys

import io

import duckdb
import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq
from PIL import Image

TYPES = {
    "string": (pa.string(), pa.large_string(), pa.string_view()),
    "uint32": (pa.uint32(),),
    "int64": (pa.int64(),),
    "float64": (pa.float64(),),
    "float32": (pa.float32(),),
    "bool": (pa.bool_(),),
    "timestamp[ns, UTC]": (pa.timestamp("ns", tz="UTC"),),
}


def check_list_f32(name, col, length):
    """list<float32> with exactly `length` values wherever not null."""
    t = col.type
    if not (pa.types.is_list(t) or pa.types.is_large_list(t) or pa.types.is_list_view(t)) or t.value_type != pa.float32():
        fail(f"column {name} has type {t}, expected list<float32>")
    for i, v in enumerate(col.to_pylist()):
        if v is not None and len(v) != length:
            fail(f"row {i}: {name} has {len(v)} values, expected {length}")


def is_list(t):
    return pa.types.is_list(t) or pa.types.is_large_list(t) or pa.types.is_list_view(t)


def check_list_u32(name, col, length):
    """list<uint32> with exactly `length` values in every row."""
    t = col.type
    if not is_list(t) or t.value_type != pa.uint32():
        fail(f"column {name} has type {t}, expected list<uint32>")
    for i, v in enumerate(col.to_pylist()):
        if v is not None and len(v) != length:
            fail(f"row {i}: {name} has {len(v)} values, expected {length}")


def check_list_list_f32(name, col, outer, inner):
    """list<list<float32>>: `outer` entries where not null, each null or `inner` values."""
    t = col.type
    if not is_list(t) or not is_list(t.value_type) or t.value_type.value_type != pa.float32():
        fail(f"column {name} has type {t}, expected list<list<float32>>")
    for i, v in enumerate(col.to_pylist()):
        if v is None:
            continue
        if len(v) != outer:
            fail(f"row {i}: {name} has {len(v)} entries, expected {outer}")
        for j, w in enumerate(v):
            if w is not None and len(w) != inner:
                fail(f"row {i}: {name}[{j}] has {len(w)} values, expected {inner}")


def check_image(name, col):
    """struct{bytes: binary PNG, path: string, always null}; each PNG 128x128 8-bit grey."""
    t = col.type
    if not pa.types.is_struct(t) or [t.field(i).name for i in range(t.num_fields)] != ["bytes", "path"]:
        fail(f"column {name} has type {t}, expected struct<bytes, path>")
    if t.field(0).type not in (pa.binary(), pa.large_binary(), pa.binary_view()):
        fail(f"{name}.bytes has type {t.field(0).type}, expected binary")
    if t.field(1).type not in TYPES["string"]:
        fail(f"{name}.path has type {t.field(1).type}, expected string")
    for i, v in enumerate(col.to_pylist()):
        if v["path"] is not None:
            fail(f"row {i}: {name}.path is {v['path']!r}, expected null")
        im = Image.open(io.BytesIO(v["bytes"]))
        if im.format != "PNG" or im.mode != "L" or im.size != (128, 128):
            fail(f"row {i}: {name} is {im.format} {im.mode} {im.size}, expected PNG L (128, 128)")


def fail(msg):
    print(f"check_table: {msg}", file=sys.stderr)
    sys.exit(1)


def main(path, schema_path):
    spec = json.load(open(schema_path))
    table = pq.read_table(path)
    names = [c["name"] for c in spec["columns"]]
    if table.column_names != names:
        fail(f"columns {table.column_names}, expected {names}")
    for c in spec["columns"]:
        col = table.column(c["name"])
        if c["type"] == "image":
            check_image(c["name"], col)
        elif c["type"] == "list<float32>":
            check_list_f32(c["name"], col, 15)
        elif c["type"] == "list<uint32>":
            check_list_u32(c["name"], col, c.get("length", 10))
        elif c["type"] == "list<list<float32>>":
            check_list_list_f32(c["name"], col, c.get("length", 10), 15)
        elif col.type not in TYPES[c["type"]]:
            fail(f"column {c['name']} has type {col.type}, expected {c['type']}")
        if not c["nullable"] and col.null_count:
            fail(f"column {c['name']} has {col.null_count} nulls, expected none")
    rows = table.to_pylist()

    con = duckdb.connect()
    duck = con.execute(f"SELECT * FROM read_parquet('{path}')").fetchall()
    if len(duck) != len(rows):
        fail(f"duckdb read {len(duck)} rows, pyarrow {len(rows)}")
    for i, (a, b) in enumerate(zip(rows, duck)):
        if tuple(a.values()) != tuple(b):
            fail(f"row {i}: duckdb {b} != pyarrow {tuple(a.values())}")

    plrows = pl.read_parquet(path).rows()
    if [tuple(r.values()) for r in rows] != plrows:
        fail("polars rows differ from pyarrow rows")

    meta = pq.read_metadata(path).metadata or {}
    aigd = meta.get(b"aigd")
    # The UTC timestamp is t to the microsecond.
    if "timestamp" in table.column_names:
        ns = table.column("timestamp").cast(pa.int64()).to_pylist()
        for i, (t, n) in enumerate(zip(table.column("t").to_pylist(), ns)):
            if n % 1000 or abs(n / 1e9 - t) > 0.6e-6:
                fail(f"row {i}: timestamp {n} ns is not t = {t} s to the microsecond")

    def plain(c):
        col = table.column(c["name"])
        # JSON has no dates: timestamps as integer nanoseconds.
        return col.cast(pa.int64()).to_pylist() if c["type"].startswith("timestamp") else col.to_pylist()

    out = {
        "rows": len(rows),
        "columns": {c["name"]: plain(c) for c in spec["columns"] if c["type"] != "image"},
        "aigd": json.loads(aigd) if aigd else None,
    }
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        fail("usage: check_table.py PARQUET SCHEMA_JSON")
    main(sys.argv[1], sys.argv[2])
