#!/usr/bin/env python3
"""Loads a dataset directory written by `aigd split` with Hugging Face `datasets`, offline, as a
data engineer would: load_dataset(DIR, "examples") and load_dataset(DIR, "frames").

Prints {"examples": {split: rows}, "frames": {split: rows}, "image": [mode, w, h],
"features": {...}}; exits 1 if loading fails.

usage: check_hf.py DATASET_DIR CACHE_DIR
"""
import json
import os
import sys

os.environ["HF_HUB_OFFLINE"] = "1"
os.environ["HF_DATASETS_OFFLINE"] = "1"
os.environ.setdefault("HF_HUB_DISABLE_TELEMETRY", "1")

from datasets import load_dataset  # noqa: E402


def main(root, cache):
    ex = load_dataset(root, "examples", cache_dir=cache)
    fr = load_dataset(root, "frames", cache_dir=cache)
    img = fr["train"][0]["image"]
    out = {
        "examples": {k: v.num_rows for k, v in ex.items()},
        "frames": {k: v.num_rows for k, v in fr.items()},
        "image": [img.mode, img.size[0], img.size[1]],
        "features": {k: str(v) for k, v in fr["train"].features.items()},
        "context_len": len(ex["train"][0]["context"]),
    }
    print(json.dumps(out))


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
