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

# Run the whole test suite: unit, property and integration tests, with the Python readers
test:
    cargo test --no-fail-fast

# Print the label accuracy figures on synthetic sessions and the real hallway walk
eval:
    cargo test --test accuracy -- --nocapture --test-threads 1

# Regenerate fixtures/ from `aigd synth` (see fixtures/README.md)
fixtures: build
    #!/usr/bin/env bash
    set -euo pipefail
    bin="${CARGO_TARGET_DIR:-target}/debug/aigd"
    rm -rf fixtures/sessions
    "$bin" synth -o fixtures/sessions --seed 11 --rate 10 --duration 90 --scene "synthetic hallway"
    "$bin" synth -o fixtures/sessions --seed 12 --rate 100 --duration 60 --scene "synthetic aisle" --mount flat --tilt 0
    "$bin" synth -o fixtures/sessions --seed 13 --rate 50 --duration 60 --scene "synthetic street" --environment outdoor --no-disturbances

# Check formatting and lints
lint:
    cargo fmt --all -- --check
    cargo clippy --all-targets -- -D warnings
