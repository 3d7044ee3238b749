#!/usr/bin/env bash
# Decoding only the needed frames (issue 15): aigd ingest against ffmpeg's full decode.
#   bench/decode.sh AIGD_BINARY [RUNS]
# Makes (once, cached in $BENCH_DIR, default /var/tmp/aigd-bench) four clips, wraps each in a
# synthetic-sensor session, and runs side by side, interleaved, RUNS times each (default 3):
#   ffmpeg -i clip -f null -          (decode every frame: the reference cost)
#   aigd ingest                        (--decode needed, the default, with the sync estimate)
#   aigd ingest --no-sync
#   aigd ingest --decode all           (every frame, with the sync estimate)
# Prints wall-time medians, the ratios to ffmpeg and the speed-up against --decode all, and
# the peak RSS (GNU time) of aigd ingest.
#   (a) 1080p30 H.264 I/P, fixed 1 s GOP, light noise, 30 s
#   (b) the same with x264's default B frames and a fixed 2 s GOP
#   (c) 1080p30 HEVC with B frames, fixed 2 s GOP, 30 s
#   (d) the real GoPro clip looped ten times (-stream_loop 9 -c copy)
set -euo pipefail
bin=$(realpath "$1")
runs=${2:-3}
dir=${BENCH_DIR:-/var/tmp/aigd-bench}
realdata=${AIGD_REALDATA:-$(dirname "$(realpath "$0")")/../../shared/realdata}
mkdir -p "$dir"
cd "$dir"

src="testsrc2=size=1920x1080:rate=30,noise=alls=4:allf=t"
enc() { # name, ffmpeg output options...
  local name=$1; shift
  if [ ! -f "$name.mp4" ]; then
    echo "bench: encoding $name.mp4 (once; kept in $dir)" >&2
    ffmpeg -v error -f lavfi -i "$src" -t 30 "$@" -pix_fmt yuv420p -y "$name.tmp.mp4"
    mv "$name.tmp.mp4" "$name.mp4"
  fi
}
enc a_h264_ip -c:v libx264 -preset veryfast -g 30 -bf 0 -sc_threshold 0
enc b_h264_b -c:v libx264 -preset veryfast -g 60 -sc_threshold 0
enc c_hevc_b -c:v libx265 -preset fast -x265-params keyint=60:min-keyint=60:scenecut=0:bframes=3:log-level=error
clips=(a_h264_ip b_h264_b c_hevc_b)
gopro="$realdata/gopro-max-walk/max-heromode.mp4"
if [ -f "$gopro" ]; then
  [ -f d_gopro_x10.mp4 ] || ffmpeg -v error -stream_loop 9 -i "$gopro" -map 0:v -c copy -y d_gopro_x10.mp4
  clips+=(d_gopro_x10)
else
  echo "bench: $gopro missing: clip (d) skipped" >&2
fi

for c in "${clips[@]}"; do
  if [ ! -d "s_$c" ]; then
    len=$(ffprobe -v error -show_entries format=duration -of csv=p=0 "$c.mp4")
    "$bin" synth -o "gen_$c" --seed 1 --duration "$(python3 -c "print(int($len) + 5)")" --force > /dev/null
    rm -rf "s_$c" && mv "gen_$c/synth-1" "s_$c" && rmdir "gen_$c"
    ln -sf "$dir/$c.mp4" "s_$c/clip.mp4"
    python3 - "s_$c/session.json" <<'PY'
import json, sys
p = sys.argv[1]
m = json.load(open(p))
m["session_id"] = "bench"
m["video"] = {"path": "clip.mp4", "start_time": 1700000000.5}
json.dump(m, open(p, "w"), indent=2)
PY
  fi
done

t() { /usr/bin/time -f "%e %M" -o time.txt "$@" > /dev/null 2>> bench.log; cat time.txt; }
: > bench.log
echo "aigd: $bin; $(nproc) cores; $runs runs each, interleaved; wall seconds, median (min..max)"
for c in "${clips[@]}"; do
  F=() N=() S=() A=() R=()
  for i in $(seq "$runs"); do
    F+=("$(t ffmpeg -v error -i "$c.mp4" -f null - | cut -d' ' -f1)")
    r=$(t "$bin" ingest "s_$c" -o "work_$c" --force)
    N+=("${r% *}"); R+=("${r#* }")
    S+=("$(t "$bin" ingest "s_$c" -o "work_$c" --force --no-sync | cut -d' ' -f1)")
    A+=("$(t "$bin" ingest "s_$c" -o "work_$c" --force --decode all | cut -d' ' -f1)")
  done
  sent=$("$bin" ingest "s_$c" -o "work_$c" --force > /dev/null && python3 -c "
import json; d = json.load(open('work_$c/bench/ingest.json'))['video']
print(f\"{d['decode']['packets_sent']} of {d['decode']['packets']} packets sent, {d['frames_decoded']} frames decoded, fallback: {d['decode']['fallback']}\")")
  python3 - "$c" "${F[*]}" "${N[*]}" "${S[*]}" "${A[*]}" "${R[*]}" "$sent" <<'PY'
import statistics as st, sys
name, f, n, s, a, r = sys.argv[1], *([float(x) for x in v.split()] for v in sys.argv[2:7])
mf, mn, ms, ma = (st.median(v) for v in (f, n, s, a))
print(f"{name}: {sys.argv[7]}")
for label, v, m in (("ffmpeg -f null", f, mf), ("aigd ingest", n, mn), ("aigd ingest --no-sync", s, ms), ("aigd ingest --decode all", a, ma)):
    print(f"  {label:<26} {m:6.2f}  ({min(v):.2f}..{max(v):.2f})")
print(f"  ratio ingest / ffmpeg: {mn / mf:.3f}; --no-sync: {ms / mf:.3f}; --decode all: {ma / mf:.3f}")
print(f"  speed-up against --decode all: {ma / mn:.2f}x")
print(f"  peak RSS aigd ingest: {max(r) / 1024:.0f} MB")
PY
done
