# aigd task menu. `./dev <recipe>` installs what is missing and runs the recipe.

set shell := ["bash", "-euo", "pipefail", "-c"]

# List the recipes
default:
    @just --list

# Build the aigd binary (dev profile)
build:
    cargo build --bin aigd

# Ingest the bundled fixture sessions (labels and frames) into out/demo and print a summary
demo: build
    "${CARGO_TARGET_DIR:-target}/debug/aigd" ingest fixtures/sessions/* -o out/demo --force

# Run the whole test suite: unit, property and integration tests, with the Python readers
test:
    cargo test --no-fail-fast

# Benchmark video ingest against ffmpeg (speed ratio, peak memory); see docs/performance.md
bench runs="5": build
    bench/video.sh "${CARGO_TARGET_DIR:-target}/debug/aigd" {{runs}}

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
