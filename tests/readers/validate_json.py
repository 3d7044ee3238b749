#!/usr/bin/env python3
"""Validates a JSON file against a JSON Schema with the `jsonschema` package.

usage: validate_json.py SCHEMA FILE
Exits 0 when valid; prints the first error and exits 1 otherwise.
"""
import json
import sys

import jsonschema

schema = json.load(open(sys.argv[1]))
jsonschema.Draft202012Validator.check_schema(schema)
try:
    jsonschema.validate(json.load(open(sys.argv[2])), schema, cls=jsonschema.Draft202012Validator)
except jsonschema.ValidationError as e:
    print(f"{sys.argv[2]}: {e.message}", file=sys.stderr)
    sys.exit(1)
