#!/usr/bin/env bash
# RUSTC_WRAPPER for the instrumented build (fuzz/run.sh): adds AFL++'s coverage passes (the
# flags cargo-afl 0.18.2 uses) to aigd and this crate only. The dependencies compile exactly
# as in an ordinary dev build, so they come from an ordinary build's cache: instrumenting them
# too (cargo afl build) recompiles polars with codegen-units=1, over an hour on two shared
# cores. The cost is that their code gives no coverage feedback of its own; aigd's code, and
# the dependency generics monomorphised in it, do.
set -euo pipefail
rustc=$1
shift
name="" prev="" bin=0 ours=0
for a in "$@"; do
  [ "$prev" = --crate-name ] && name=$a
  [ "$prev" = --crate-type ] && [ "$a" = bin ] && bin=1
  case "$a" in src/bin/*.rs) ours=1 ;; esac
  prev=$a
done
# aigd's library, this crate's library, and this crate's binaries (the targets).
case "$name" in aigd | aigd_fuzz) ours=1 ;; esac
[ "$ours" = 1 ] || exec "$rustc" "$@"
flags=(-C debug-assertions -C overflow_checks -C passes=sancov-module
       -C llvm-args=-sanitizer-coverage-level=3 -C llvm-args=-sanitizer-coverage-trace-pc-guard
       -C llvm-args=-sanitizer-coverage-prune-blocks=0
       -C llvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing)
[ "$bin" = 1 ] && flags+=(-C "link-arg=$AIGD_AFL_RT")
exec "$rustc" "$@" "${flags[@]}"
