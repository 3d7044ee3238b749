#!/usr/bin/env bash
# Dataset assembly benchmark (issue 14: `aigd split` and `aigd validate` linear in the examples,
# peak RSS at most 300 MB at 57 h).
#   bench/split.sh AIGD_BINARY [RUNS]
# Takes the 1 h, 10 h and 57 h corpora of bench/corpus.sh (made and cached on the first run:
# 16 min of CPU, so about 9 min on an idle 2-core machine; 31 min under load), then runs
# `aigd split` and `aigd validate` on each, interleaved (split 1 h, validate 1 h, split 10 h,
# ..., validate 57 h), RUNS rounds (default 3). Prints
# wall-time medians (min..max), peak RSS from GNU time (median and largest), the ratios against
# 1 h, and the load average before and after. The datasets are left in
# ${BENCH_DIR:-/var/tmp/aigd-bench}/split/ds-{h1,h10,h57}.
set -euo pipefail
bin=$(realpath "$1")
runs=${2:-3}
here=$(dirname "$(realpath "$0")")
corpus=$("$here/corpus.sh" "$bin")
dir=${BENCH_DIR:-/var/tmp/aigd-bench}/split
mkdir -p "$dir"
cd "$dir"

t() { /usr/bin/time -f "%e %M" -o time.txt "$@" > /dev/null 2>> bench.log; cat time.txt; }
: > bench.log
: > runs.txt
load_before=$(cut -d' ' -f1-3 /proc/loadavg)
for i in $(seq "$runs"); do
  for c in h1 h10 h57; do
    echo "split $c $(t "$bin" split "$corpus/$c" -o "ds-$c" --force)" >> runs.txt
    echo "validate $c $(t "$bin" validate "ds-$c")" >> runs.txt
  done
done
load_after=$(cut -d' ' -f1-3 /proc/loadavg)
python3 - runs.txt "$corpus" "$load_before" "$load_after" <<'PY'
import collections, json, statistics, sys
runs, corpus, before, after = sys.argv[1:5]
t, m = collections.defaultdict(list), collections.defaultdict(list)
for line in open(runs):
    cmd, c, secs, kb = line.split()
    t[cmd, c].append(float(secs))
    m[cmd, c].append(int(kb) / 1024)
ex = {c: sum(s["examples"] for s in json.load(open(f"ds-{c}/manifest.json"))["sessions"])
      for c in ("h1", "h10", "h57")}
label = {"h1": "1 h", "h10": "10 h", "h57": "57 h"}
md = statistics.median
print(f"corpus {corpus} ({open(corpus + '/.done').read().strip()})")
print(f"{len(t['split', 'h1'])} rounds, interleaved; wall seconds median (min..max); "
      "peak RSS MB median (largest)")
for cmd in ("split", "validate"):
    for c in ("h1", "h10", "h57"):
        ts, ms = t[cmd, c], m[cmd, c]
        print(f"  {cmd:<8} {label[c]:>4} {ex[c]:>7} examples  {md(ts):7.2f} s "
              f"({min(ts):.2f}..{max(ts):.2f})  {md(ms):5.0f} MB ({max(ms):.0f})")
for cmd in ("split", "validate"):
    for c in ("h10", "h57"):
        print(f"{cmd} {label[c]} / 1 h: time {md(t[cmd, c]) / md(t[cmd, 'h1']):.2f} "
              f"(linear: {ex[c] / ex['h1']:.2f}), peak RSS {md(m[cmd, c]) / md(m[cmd, 'h1']):.2f}")
print(f"load average before {before}, after {after}")
PY
