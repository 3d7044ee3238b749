#!/usr/bin/env python3
"""Independent check of a dataset directory written by `aigd split`.

- every Parquet file read with pyarrow and with DuckDB (same row counts);
- DuckDB queries all splits at once with read_parquet('DIR/*/examples.parquet', filename=true):
  scenes per split, and context frames that do not resolve to a frame of the same split;
- every MCAP file read with the Python `mcap` library (validate_crcs=True), every message decoded:
  protobuf with mcap-protobuf-support, JSON with json.loads.

Prints one JSON object with what it found; exits 1 with a message when a reader fails.

usage: check_dataset.py DATASET_DIR
"""
import glob
import json
import os
import sys

import duckdb
import pyarrow.parquet as pq
from mcap.decoder import DecoderFactory as BaseFactory
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory as ProtobufFactory


class JsonFactory(BaseFactory):
    def decoder_for(self, message_encoding, schema):
        if message_encoding == "json":
            return lambda data: json.loads(data)
        return None


def main(root):
    out = {"splits": {}, "mcap": {}}
    con = duckdb.connect()
    for split in ("train", "val", "test"):
        ex = pq.read_table(os.path.join(root, split, "examples.parquet"))
        fr = pq.read_table(os.path.join(root, split, "frames.parquet"))
        ex_duck = con.execute(
            "SELECT count(*) FROM read_parquet(?)", [os.path.join(root, split, "examples.parquet")]
        ).fetchone()[0]
        fr_duck = con.execute(
            "SELECT count(*) FROM read_parquet(?)", [os.path.join(root, split, "frames.parquet")]
        ).fetchone()[0]
        if ex_duck != ex.num_rows or fr_duck != fr.num_rows:
            sys.exit(f"{split}: pyarrow and DuckDB disagree on row counts")
        cols = ex.to_pydict()
        multi = sum(1 for l, r, f in zip(cols["left"], cols["right"], cols["front"]) if l + r + f >= 2)
        out["splits"][split] = {
            "examples": ex.num_rows,
            "frames": fr.num_rows,
            "left": sum(cols["left"]),
            "right": sum(cols["right"]),
            "front": sum(cols["front"]),
            "multi": multi,
            "relabeled": sum(1 for s in cols["label_source"] if s == "relabel"),
            "examples_schema": {f.name: str(f.type) for f in ex.schema},
            "frames_schema": {f.name: str(f.type) for f in fr.schema},
        }
    pattern = os.path.join(root, "*", "examples.parquet")
    rows = con.execute(
        f"""SELECT regexp_extract(filename, '([a-z]+)[/\\\\]examples\\.parquet$', 1) AS split,
                   scene, count(*) AS n
            FROM read_parquet('{pattern}', filename=true) GROUP BY ALL ORDER BY ALL"""
    ).fetchall()
    scenes = {}
    for split, scene, n in rows:
        scenes.setdefault(scene, {})[split] = n
    out["scenes"] = scenes
    out["total_examples"] = con.execute(
        f"SELECT count(*) FROM read_parquet('{pattern}', filename=true)"
    ).fetchone()[0]
    unresolved = 0
    for split in ("train", "val", "test"):
        e = os.path.join(root, split, "examples.parquet")
        f = os.path.join(root, split, "frames.parquet")
        unresolved += con.execute(
            f"""WITH c AS (SELECT session_id, unnest(context) AS k FROM read_parquet('{e}'))
                SELECT count(*) FROM c ANTI JOIN read_parquet('{f}') fr
                ON c.session_id = fr.session_id AND c.k = fr.frame_index"""
        ).fetchone()[0]
    out["unresolved_context"] = unresolved

    factories = [ProtobufFactory(), JsonFactory()]
    for path in sorted(glob.glob(os.path.join(root, "*", "mcap", "*.mcap"))):
        rel = os.path.relpath(path, root).replace(os.sep, "/")
        counts = {}
        bad_images = 0
        with open(path, "rb") as fh:
            reader = make_reader(fh, validate_crcs=True, decoder_factories=factories)
            meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            for schema, channel, message, decoded in reader.iter_decoded_messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                if channel.topic == "/camera/gray":
                    if not (decoded.encoding == "mono8" and decoded.width == 128
                            and decoded.height == 128 and len(decoded.data) == 128 * 128):
                        bad_images += 1
                    stamp = decoded.timestamp.seconds * 10**9 + decoded.timestamp.nanos
                    if abs(stamp - message.log_time) > 1:
                        sys.exit(f"{rel}: image timestamp {stamp} != log_time {message.log_time}")
                elif channel.topic == "/gps":
                    if not (-90 <= decoded.latitude <= 90):
                        sys.exit(f"{rel}: bad latitude {decoded.latitude}")
                elif channel.topic == "/labels":
                    if not decoded["labels"]:
                        sys.exit(f"{rel}: an example with no labels")
        out["mcap"][rel] = {"topics": counts, "bad_images": bad_images, "metadata": meta}
    print(json.dumps(out))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
