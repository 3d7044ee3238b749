# aigd task menu. `./dev <recipe>` installs what is missing and runs the recipe.

set shell := ["bash", "-euo", "pipefail", "-c"]

# List the recipes
default:
    @just --list

# Build the aigd binary (dev profile)
build:
    cargo build --bin aigd

# Label the bundled fixture sessions into out/demo and print a summary
demo: build
    #!/usr/bin/env bash
    set -euo pipefail
    bin="${CARGO_TARGET_DIR:-target}/debug/aigd"
    mkdir -p out/demo
    for s in fixtures/sessions/*/; do
        "$bin" label "$s" -o "out/demo/$(basename "$s")" --force
    done
    echo "labels written under out/demo/<session_id>/labels.parquet"

# Run the whole test suite: unit, property and integration tests, with the Python readers
test:
    cargo test --no-fail-fast

# Print the label accuracy figures on synthetic sessions and the real hallway walk
eval:
    cargo test --test accuracy -- --nocapture --test-threads 1

# Regenerate fixtures/sessions from `aigd synth` (see fixtures/README.md)
fixtures: build
    rm -rf fixtures/sessions
    fixtures/regenerate.sh "${CARGO_TARGET_DIR:-target}/debug/aigd" fixtures/sessions

# Check formatting and lints
lint:
    cargo fmt --all -- --check
    cargo clippy --all-targets -- -D warnings
