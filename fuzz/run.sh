#!/usr/bin/env bash
# Coverage-guided fuzzing of aigd with AFL++ (issue 17), run by `just fuzz SECONDS [TARGET...]`:
# installs cargo-afl when missing, builds the instrumented targets of fuzz/, makes the base
# directory and the seeds from fixtures/ (and ../shared/realdata for the GoPro targets), runs
# afl-fuzz on each target for SECONDS, then prints what each found. See docs/reliability.md.
#
# Environment: AIGD_FUZZ_TARGET_DIR (instrumented build, default /var/tmp/aigd-target-fuzz),
# AIGD_FUZZ_OUT (seeds, corpora, crashes; default /var/tmp/aigd-fuzz; a second run resumes the
# corpora), AIGD_FUZZ_JOBS (targets fuzzed at once, default 1), AIGD_FUZZ_MEM_MB (afl-fuzz -m,
# default 4096), AIGD_FUZZ_TIMEOUT_MS (afl-fuzz -t: a case slower than this is a hang, default
# 5000), AIGD_FUZZ_INSTRUMENT (aigd, the default, or all; see below).
set -euo pipefail
cd "$(dirname "$0")"

seconds="${1:-60}"
shift || true
cargo_afl_version=0.18.2

export PATH="$HOME/.cargo/bin:$PATH"
if [ "$(cargo afl --version 2>/dev/null | awk '{print $2}')" != "$cargo_afl_version" ]; then
  echo "fuzz: installing cargo-afl $cargo_afl_version" >&2
  cargo install --locked --quiet cargo-afl --version "$cargo_afl_version" >&2
fi
# cargo-afl builds AFL++ and its LLVM runtime for this rustc (clang and make needed).
data="${XDG_DATA_HOME:-$HOME/.local/share}/afl.rs"
rustc_dir="rustc-$(rustc --version | awk '{print $2}')"
if ! compgen -G "$data/$rustc_dir-*/afl.rs-$cargo_afl_version/afl/bin/afl-fuzz" >/dev/null; then
  echo "fuzz: building AFL++ (cargo afl config --build)" >&2
  cargo afl config --build --force >&2
fi

# The instrumented build has its own target dir. rustc-afl.sh adds AFL++'s coverage passes
# to aigd and this crate only; the dependencies compile as in an ordinary dev build (the
# profiles in fuzz/Cargo.toml match aigd's), so a first run copies an ordinary build's cache
# (CARGO_TARGET_DIR as it was, else ../target) and reuses its polars and ffmpeg-next. Debug
# assertions and overflow checks are on in the instrumented code: an overflow is a crash.
# AIGD_FUZZ_INSTRUMENT=all instruments every crate instead (cargo afl build: codegen-units=1
# at AFL_OPT_LEVEL, default 1; over an hour cold on two shared cores, in $target_dir-all).
ordinary="${CARGO_TARGET_DIR:-$PWD/../target}"
target_dir="${AIGD_FUZZ_TARGET_DIR:-/var/tmp/aigd-target-fuzz}"
start=$(date +%s)
if [ "${AIGD_FUZZ_INSTRUMENT:-aigd}" = all ]; then
  export CARGO_TARGET_DIR="$target_dir-all" AFL_OPT_LEVEL="${AFL_OPT_LEVEL:-1}"
  nice -n 10 cargo afl build --locked --bins >&2
else
  export CARGO_TARGET_DIR="$target_dir"
  if [ ! -d "$CARGO_TARGET_DIR" ] && [ -d "$ordinary/debug/deps" ]; then
    echo "fuzz: copying the dependencies' build cache from $ordinary" >&2
    cp -a "$ordinary" "$CARGO_TARGET_DIR"
  fi
  rt=$(compgen -G "$data/$rustc_dir-*/afl.rs-$cargo_afl_version/afl-llvm/afl-compiler-rt.o" | head -1)
  RUSTC_WRAPPER="$PWD/rustc-afl.sh" AIGD_AFL_RT="$rt" nice -n 10 cargo build --locked --bins >&2
fi
echo "fuzz: instrumented build took $(( $(date +%s) - start )) s" >&2
bin="$CARGO_TARGET_DIR/debug"

out="${AIGD_FUZZ_OUT:-/var/tmp/aigd-fuzz}"
mkdir -p "$out"
export AIGD_FUZZ_BASE="$out/base" AIGD_FUZZ_SCRATCH="$out/scratch"
"$bin/seeds" "$out"

if [ $# -gt 0 ]; then targets=("$@"); else
  mapfile -t targets < <(sed -n '/^pub const TARGETS/,/^];/p' src/targets.rs | grep -o '"[a-z0-9-]*"' | tr -d '"')
fi

# No root here: core dumps may go to a pipe (core_pattern) and the CPU governor is not ours.
export AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 AFL_NO_UI=1
# Other builds share the cores: no pinning; resume a corpus left by an earlier run.
export AFL_NO_AFFINITY=1 AFL_AUTORESUME=1
# Each target's setup (copying its base files) runs before the fork server starts.
export AFL_FORKSRV_INIT_TMOUT=60000
mem="${AIGD_FUZZ_MEM_MB:-4096}" tmout="${AIGD_FUZZ_TIMEOUT_MS:-5000}" jobs="${AIGD_FUZZ_JOBS:-1}"

run_one() {
  local t=$1
  echo "fuzz: $t for ${seconds} s" >&2
  # afl-fuzz exits 0 when -V runs out; a setup failure is reported in the log and the table.
  nice -n 10 cargo afl fuzz -i "$out/in/$t" -o "$out/out/$t" -V "$seconds" -m "$mem" -t "$tmout" \
    -- "$bin/$t" >"$out/out/$t.log" 2>&1 || echo "fuzz: $t: afl-fuzz failed, see $out/out/$t.log" >&2
}
mkdir -p "$out/out"
running=0
for t in "${targets[@]}"; do
  if [ ! -d "$out/in/$t" ]; then echo "fuzz: $t has no seeds, skipped" >&2; continue; fi
  run_one "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then wait -n || true; running=$((running - 1)); fi
done
wait
rm -rf "$AIGD_FUZZ_SCRATCH"

stat() { sed -n "s/^$2 *: //p" "$1" 2>/dev/null | head -1; }
printf '%-20s %8s %11s %9s %7s %17s %8s %6s\n' target seconds execs execs/s corpus edges crashes hangs
for t in "${targets[@]}"; do
  s="$out/out/$t/default/fuzzer_stats"
  [ -f "$s" ] || { printf '%-20s (no stats)\n' "$t"; continue; }
  printf '%-20s %8s %11s %9s %7s %17s %8s %6s\n' "$t" "$(stat "$s" run_time)" \
    "$(stat "$s" execs_done)" "$(stat "$s" execs_per_sec)" "$(stat "$s" corpus_count)" \
    "$(stat "$s" edges_found)/$(stat "$s" total_edges)" \
    "$(stat "$s" saved_crashes)" "$(stat "$s" saved_hangs)"
done
echo "crashes and hangs: $out/out/<target>/default/{crashes,hangs}/; logs: $out/out/<target>.log"
echo "keep a minimised one (cargo afl tmin) in fuzz/regressions/<target>/ and cargo test replays it"
