#!/usr/bin/env bash
# Video ingest benchmark (issue: decoding at the decoder's speed, bounded memory).
#   bench/video.sh AIGD_BINARY [RUNS]
# Generates a 1080p30 H.264 clip of 30 s at about 16 Mbit/s with per-frame noise (so it costs
# like camera footage) and a 5 min clip made by repeating it, wraps each in a session, and
# measures side by side in one run, interleaved, RUNS times each (default 5):
#   aigd ingest; aigd ingest --no-sync (without the sync estimate's image-motion measurement);
#   ffmpeg decode only (-f null); the ffmpeg 2 fps 128x128 grey pipeline.
# Prints wall-time medians, the ratios, and peak RSS (GNU time) of aigd for both clip lengths.
set -euo pipefail
bin=$(realpath "$1")
runs=${2:-5}
dir=${BENCH_DIR:-/var/tmp/aigd-bench}
mkdir -p "$dir"
cd "$dir"

if [ ! -f clip30.mp4 ]; then
  echo "bench: encoding the 30 s 1080p30 clip (once; kept in $dir)" >&2
  ffmpeg -v error -f lavfi -i "testsrc2=size=1920x1080:rate=30,noise=alls=25:allf=t+u" -t 30 \
    -c:v libx264 -preset veryfast -b:v 16M -maxrate 16M -bufsize 32M -pix_fmt yuv420p -y clip30.mp4
fi
if [ ! -f clip300.mp4 ]; then
  ffmpeg -v error -stream_loop 9 -i clip30.mp4 -c copy -y clip300.mp4
fi
for len in 30 300; do
  if [ ! -d "s$len" ]; then
    "$bin" synth -o "gen$len" --seed 1 --duration $((len + 5)) --force > /dev/null
    rm -rf "s$len" && mv "gen$len/synth-1" "s$len" && rmdir "gen$len"
    ln -sf "$dir/clip$len.mp4" "s$len/clip.mp4"
    python3 - "s$len/session.json" <<'PY'
import json, sys
p = sys.argv[1]
m = json.load(open(p))
m["session_id"] = "bench"
m["video"] = {"path": "clip.mp4", "start_time": 1700000000.5}
json.dump(m, open(p, "w"), indent=2)
PY
  fi
done

bitrate=$(ffprobe -v error -select_streams v:0 -show_entries format=bit_rate -of csv=p=0 clip30.mp4)
echo "clip: 1920x1080 30 fps H.264, 30 s, $((bitrate / 1000)) kbit/s; $(nproc) cores"

t() { /usr/bin/time -f "%e %M" -o time.txt "$@" > /dev/null 2>> bench.log; cat time.txt; }
: > bench.log
declare -a A N F P
for i in $(seq "$runs"); do
  A+=("$(t "$bin" ingest s30 -o work --force | cut -d' ' -f1)")
  N+=("$(t "$bin" ingest s30 -o work --force --no-sync | cut -d' ' -f1)")
  F+=("$(t ffmpeg -v error -i clip30.mp4 -f null - | cut -d' ' -f1)")
  P+=("$(t ffmpeg -v error -i clip30.mp4 -vf fps=2,scale=128:128:flags=area,format=gray -f rawvideo -y /dev/null | cut -d' ' -f1)")
done
rss30=$(t "$bin" ingest s30 -o work --force | cut -d' ' -f2)
rss300=$(t "$bin" ingest s300 -o work300 --force | cut -d' ' -f2)
python3 - "${A[*]}" "${F[*]}" "${P[*]}" "$rss30" "$rss300" "${N[*]}" <<'PY'
import statistics, sys
a, f, p = ([float(x) for x in s.split()] for s in sys.argv[1:4])
n = [float(x) for x in sys.argv[6].split()]
ma, mf, mp, mn = (statistics.median(v) for v in (a, f, p, n))
print(f"runs: {len(a)} each, interleaved; wall seconds, median (min..max)")
for name, v, m in (("aigd ingest", a, ma), ("aigd ingest --no-sync", n, mn), ("ffmpeg decode only", f, mf), ("ffmpeg fps=2,scale,gray", p, mp)):
    print(f"  {name:<26} {m:6.2f}  ({min(v):.2f}..{max(v):.2f})")
print(f"ratio aigd / decode-only:   {ma / mf:.3f}  (target <= 1.05)")
print(f"sync estimate's cost, ingest / ingest --no-sync: {ma / mn:.3f}  (target: a few percent)")
print(f"ratio aigd / ffmpeg pipeline: {ma / mp:.3f}")
r30, r300 = int(sys.argv[4]) / 1024, int(sys.argv[5]) / 1024
print(f"peak RSS aigd ingest: 30 s clip {r30:.0f} MB, 5 min clip {r300:.0f} MB  (target <= 150 MB, flat)")
PY
