#!/usr/bin/env python3
"""Damages a dataset directory on purpose, for the tests of `aigd validate`.

usage:
  corrupt.py drop-frame-row DATASET SPLIT ROW     remove one row of SPLIT/frames.parquet
  corrupt.py copy-scene DATASET FROM TO SCENE     append FROM's examples of SCENE to TO's
  corrupt.py regroup DATASET SPLIT FILE ROWS      rewrite SPLIT/FILE in row groups of ROWS rows
  corrupt.py duplicate-frame-row DATASET SPLIT ROW ROWS
                                                  append a copy of row ROW of SPLIT/frames.parquet,
                                                  writing row groups of ROWS rows
  corrupt.py fix-manifest DATASET                 recompute every sha256 and size, so that only
                                                  the deeper checks can see the damage
"""
import hashlib
import json
import os
import sys

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq


def plain_type(t):
    """The same type without the view layouts polars writes (pyarrow cannot slice them)."""
    if t == pa.string_view():
        return pa.string()
    if t == pa.binary_view():
        return pa.binary()
    if pa.types.is_struct(t):
        return pa.struct([pa.field(f.name, plain_type(f.type), f.nullable) for f in t])
    if pa.types.is_large_list(t) or pa.types.is_list(t):
        return pa.large_list(plain_type(t.value_type))
    return t


def read(path):
    t = pq.read_table(path)
    return t.cast(pa.schema([pa.field(f.name, plain_type(f.type), f.nullable) for f in t.schema]))


def rewrite(path, table, row_group_size=None):
    meta = pq.read_metadata(path).metadata
    pq.write_table(table.replace_schema_metadata(meta), path, row_group_size=row_group_size)


def main(cmd, root, *args):
    if cmd == "drop-frame-row":
        split, row = args[0], int(args[1])
        p = os.path.join(root, split, "frames.parquet")
        t = read(p)
        keep = [i for i in range(t.num_rows) if i != row]
        rewrite(p, t.take(keep))
    elif cmd == "copy-scene":
        src, dst, scene = args
        a = read(os.path.join(root, src, "examples.parquet"))
        p = os.path.join(root, dst, "examples.parquet")
        b = read(p)
        extra = a.filter(pc.equal(a["scene"], scene))
        if extra.num_rows == 0:
            sys.exit(f"no examples of scene {scene!r} in {src}")
        rewrite(p, pa.concat_tables([b, extra.cast(b.schema)]))
    elif cmd == "regroup":
        split, name, rows = args[0], args[1], int(args[2])
        p = os.path.join(root, split, name)
        rewrite(p, read(p), rows)
    elif cmd == "duplicate-frame-row":
        split, row, rows = args[0], int(args[1]), int(args[2])
        p = os.path.join(root, split, "frames.parquet")
        t = read(p)
        rewrite(p, pa.concat_tables([t, t.slice(row, 1)]), rows)
    elif cmd == "fix-manifest":
        mp = os.path.join(root, "manifest.json")
        m = json.load(open(mp))
        for f in m["files"]:
            data = open(os.path.join(root, f["path"]), "rb").read()
            f["bytes"] = len(data)
            f["sha256"] = hashlib.sha256(data).hexdigest()
        json.dump(m, open(mp, "w"), indent=2)
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(*sys.argv[1:])
