#!/usr/bin/env bash
# The dataset-assembly benchmark corpus (issue 14): 57 h of synthetic sessions at the paper's
# scale of examples, made once and cached, then reused by every `just bench`.
#   bench/corpus.sh AIGD_BINARY          prints the corpus directory on stdout
# 684 sessions of 300 s (57 h), 10 Hz sensors and tiny test-pattern video (64×64 at 2 fps, the
# label grid's rate, so that every decoded frame is kept), spread over 60 scenes (42 indoor,
# 18 outdoor; session i is in scene i mod 60), all ingested with `aigd ingest` into one work
# dir. The 1 h, 10 h and 57 h corpora are the first 12, 120 and 684 sessions, as directories of
# symbolic links to the ingested sessions, so every size is the same kind of data.
# Ingest writes 128×128 grayscale PNGs whatever the video's size; the test pattern compresses to
# about 0.4 KB a frame, where camera footage gives about 10 KB (see docs/performance.md).
# Cached in ${BENCH_CORPUS:-/var/tmp/aigd-bench-corpus}/<key>, where the key hashes this script
# and `aigd --version`; a change to ingest's output without a version bump needs the cache
# removed by hand. A partial corpus (no .done) is rebuilt.
set -euo pipefail
bin=$(realpath "$1")
here=$(dirname "$(realpath "$0")")
key=$( (cat "$here/corpus.sh"; "$bin" --version) | sha256sum | cut -c1-16)
root=${BENCH_CORPUS:-/var/tmp/aigd-bench-corpus}
dir=$root/$key
jobs=${BENCH_JOBS:-$(nproc)}
sessions=684
scenes=60
if [ -f "$dir/.done" ]; then
  echo "$dir"
  exit 0
fi
rm -rf "$dir" && mkdir -p "$dir"
start=$(date +%s)
echo "bench: generating the corpus ($sessions sessions x 300 s = 57 h, once; cached in $dir)" >&2
# session i: seed 1000 + i, scene i mod 60, outdoor when the scene's index mod 10 is 7..9.
for i in $(seq 0 $((sessions - 1))); do
  j=$((i % scenes))
  env=indoor
  [ $((j % 10)) -ge 7 ] && env=outdoor
  echo "$((1000 + i)) scene-$(printf %02d "$j") $env"
done | xargs -P "$jobs" -L 1 sh -c '"$0" synth -o "$1" --seed "$2" --duration 300 --rate 10 \
  --video --video-fps 2 --video-size 64x64 --scene "$3" --environment "$4" > /dev/null' \
  "$bin" "$dir/sessions"
synthed=$(date +%s)
echo "bench: synthesised in $((synthed - start)) s; ingesting with --jobs $jobs" >&2
"$bin" ingest "$dir"/sessions/* -o "$dir/work" --jobs "$jobs" > /dev/null 2>> "$dir/ingest.log"
done_at=$(date +%s)
echo "bench: ingested in $((done_at - synthed)) s" >&2
for c in "h1 12" "h10 120" "h57 $sessions"; do
  read -r name n <<< "$c"
  mkdir -p "$dir/$name"
  for i in $(seq 0 $((n - 1))); do
    ln -s "../work/synth-$((1000 + i))" "$dir/$name/synth-$((1000 + i))"
  done
done
printf 'synth %d s, ingest %d s, total %d s, %s jobs, %s\n' $((synthed - start)) \
  $((done_at - synthed)) $((done_at - start)) "$jobs" "$("$bin" --version)" > "$dir/.done"
echo "$dir"
