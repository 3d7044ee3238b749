#!/usr/bin/env bash
# Dataset assembly benchmark (issue: split time linear in the corpus, memory flat).
#   bench/split.sh AIGD_BINARY [RUNS]
# Synthesises two corpora of 300 s sessions with test-pattern video across ten scenes (seven
# indoor, three outdoor): 1 hour (12 sessions) and 3 hours (36 sessions), ingests each once
# (kept in $BENCH_DIR), then times `aigd split` on both, interleaved, RUNS times each
# (default 5), and `aigd validate` once each. Prints wall-time medians, the 3 h / 1 h ratio and
# peak RSS (GNU time).
set -euo pipefail
bin=$(realpath "$1")
runs=${2:-5}
dir=${BENCH_DIR:-/var/tmp/aigd-bench}/split
mkdir -p "$dir"
cd "$dir"

scenes=("atrium indoor" "library indoor" "lab-corridor indoor" "dorm indoor" "cafeteria indoor"
        "gym indoor" "garage indoor" "main-street outdoor" "park outdoor" "campus-loop outdoor")
corpus() { # NAME SESSIONS
  local name=$1 n=$2
  [ -d "$name/work" ] && return
  rm -rf "$name" && mkdir -p "$name"
  echo "bench: synthesising and ingesting $name ($n sessions x 300 s, once; kept in $dir)" >&2
  for i in $(seq 0 $((n - 1))); do
    read -r scene env <<< "${scenes[$((i % 10))]}"
    "$bin" synth -o "$name/sessions" --seed $((1000 + i)) --duration 300 --video \
      --scene "$scene" --environment "$env" > /dev/null
  done
  "$bin" ingest "$name"/sessions/* -o "$name/work" > /dev/null
}
corpus h1 12
corpus h3 36

t() { /usr/bin/time -f "%e %M" -o time.txt "$@" > /dev/null 2>> bench.log; cat time.txt; }
: > bench.log
declare -a T1 T3 M1 M3
for i in $(seq "$runs"); do
  r=$(t "$bin" split h1/work -o h1/ds --force); T1+=("${r% *}"); M1+=("${r#* }")
  r=$(t "$bin" split h3/work -o h3/ds --force); T3+=("${r% *}"); M3+=("${r#* }")
done
v1=$(t "$bin" validate h1/ds); v3=$(t "$bin" validate h3/ds)
e1=$(python3 -c "import json;m=json.load(open('h1/ds/manifest.json'));print(sum(s['examples'] for s in m['sessions']))")
e3=$(python3 -c "import json;m=json.load(open('h3/ds/manifest.json'));print(sum(s['examples'] for s in m['sessions']))")
python3 - "${T1[*]}" "${T3[*]}" "${M1[*]}" "${M3[*]}" "$v1" "$v3" "$e1" "$e3" <<'PY'
import statistics, sys
t1, t3, m1, m3 = ([float(x) for x in s.split()] for s in sys.argv[1:5])
v1, v3 = (s.split() for s in sys.argv[5:7])
e1, e3 = int(sys.argv[7]), int(sys.argv[8])
md = statistics.median
print(f"runs: {len(t1)} each, interleaved; wall seconds, median (min..max); peak RSS median")
for name, t, m, e in (("split 1 h (12 sessions)", t1, m1, e1), ("split 3 h (36 sessions)", t3, m3, e3)):
    print(f"  {name:<26} {md(t):6.2f} s ({min(t):.2f}..{max(t):.2f})  {md(m) / 1024:6.0f} MB  {e} examples")
print(f"time ratio 3 h / 1 h: {md(t3) / md(t1):.2f}  (linear: {e3 / e1:.2f})")
print(f"peak RSS ratio 3 h / 1 h: {md(m3) / md(m1):.2f}  (flat: 1.00)")
print(f"validate: 1 h {float(v1[0]):.2f} s {int(v1[1]) / 1024:.0f} MB; 3 h {float(v3[0]):.2f} s {int(v3[1]) / 1024:.0f} MB")
PY
