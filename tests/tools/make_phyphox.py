#!/usr/bin/env python3
"""Builds a phyphox CSV export from a canonical aigd session, the way the app writes it (see
the real export in ../shared/realdata/phyphox-hallway-loop and phyphox's documentation of its
CSV export): one file per sensor with quoted headers carrying units, numbers in the app's
"%.9E" notation, times in seconds of *experiment time* (which stops while the recording is
paused), and meta/time.csv with the START/PAUSE events, each with its experiment time and the
system time (Unix s) at which it happened.

usage: make_phyphox.py SESSION_DIR OUT_DIR [options]
  --pause AT LEN        pause the recording AT s after its start for LEN s: samples in that
                        stretch are not written, experiment time runs on across it, and
                        meta/time.csv gets PAUSE at AT and START at AT (system time +LEN)
  --no-meta             write no meta/ folder (an export without the start time)
  --no-magnetometer     write no Magnetometer.csv
  --repeat-location     repeat the first Location.csv row, and add one row back in time
  --nan-rows N          write N rows of NaN into each sensor file, spread over the recording
  --upside-down         the phone upside down: every vector turned 180° about the device's z
                        axis (x -> -x, y -> -y), as when it sits head-down in a pocket
  --custom              write a custom experiment instead: Acceleration.csv with headers
                        without units ("Acceleration x"), thinned to 5 Hz
"""
import argparse
import csv
import os
import sys


def fmt(v):
    """A number as phyphox (Java) writes it: 1.707798615E0, 3.446083327E-3, NaN."""
    if v != v:
        return "NaN"
    m, e = ("%.9E" % v).split("E")
    return f"{m}E{int(e)}"


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("src")
    ap.add_argument("out")
    ap.add_argument("--pause", nargs=2, type=float, metavar=("AT", "LEN"))
    ap.add_argument("--no-meta", dest="meta", action="store_false")
    ap.add_argument("--no-magnetometer", dest="mag", action="store_false")
    ap.add_argument("--repeat-location", action="store_true")
    ap.add_argument("--nan-rows", type=int, default=0)
    ap.add_argument("--upside-down", action="store_true")
    ap.add_argument("--custom", action="store_true")
    a = ap.parse_args(argv)
    src, out, pause, meta, mag = a.src, a.out, a.pause, a.meta, a.mag
    repeat_location, nan_rows, upside_down, custom = a.repeat_location, a.nan_rows, a.upside_down, a.custom
    os.makedirs(out, exist_ok=True)
    rows = list(csv.DictReader(open(os.path.join(src, "sensors.csv"))))
    t0 = float(rows[0]["time"])
    flip = (-1.0, -1.0, 1.0) if upside_down else (1.0, 1.0, 1.0)

    def experiment_time(t):
        """Seconds of experiment time of Unix time t, or None inside the pause."""
        rel = t - t0
        if pause is None or rel < pause[0]:
            return rel
        if rel < pause[0] + pause[1]:
            return None
        return rel - pause[1]

    def vec(r, keys):
        return [float(r[k]) * f for k, f in zip(keys, flip)]

    def write(name, header, keys, every=1):
        with open(os.path.join(out, name), "w", newline="") as f:
            f.write(",".join('"%s"' % h for h in header) + "\n")
            kept = [r for r in rows[::every] if experiment_time(float(r["time"])) is not None]
            step = max(1, len(kept) // (nan_rows + 1)) if nan_rows else 0
            for j, r in enumerate(kept):
                te = experiment_time(float(r["time"]))
                f.write(",".join(fmt(v) for v in [te] + vec(r, keys)) + "\n")
                if step and j % step == step // 2 and j // step < nan_rows:
                    # phyphox writes NaN for a sensor without a value at that time.
                    f.write(",".join(fmt(v) for v in [te + 1e-4, float("nan"), float("nan"), float("nan")]) + "\n")

    if custom:
        write("Acceleration.csv", ["Time (s)", "Acceleration x", "Acceleration y", "Acceleration z"],
              ("ax", "ay", "az"), every=max(1, round(len(rows) / (float(rows[-1]["time"]) - t0) / 5)))
    else:
        write("Accelerometer.csv", ["Time (s)", "X (m/s^2)", "Y (m/s^2)", "Z (m/s^2)"], ("ax", "ay", "az"))
    write("Gyroscope.csv", ["Time (s)", "X (rad/s)", "Y (rad/s)", "Z (rad/s)"], ("gx", "gy", "gz"))
    if mag and not custom:
        write("Magnetometer.csv", ["Time (s)", "X (µT)", "Y (µT)", "Z (µT)"], ("mx", "my", "mz"))
    gps = os.path.join(src, "gps.csv")
    if os.path.exists(gps):
        fixes = list(csv.DictReader(open(gps)))
        with open(os.path.join(out, "Location.csv"), "w", newline="") as f:
            f.write('"Time (s)","Latitude (°)","Longitude (°)","Height (m)","Velocity (m/s)",'
                    '"Direction (°)","Horizontal Accuracy (m)","Vertical Accuracy (°)"\n')
            lines = []
            for r in fixes:
                te = experiment_time(float(r["time"]))
                if te is None:
                    continue
                lines.append(",".join(fmt(v) for v in [te, float(r["lat"]), float(r["lon"]), 10.0, -1.0, -1.0,
                                                        float(r["accuracy_m"]), 3.0]))
            if repeat_location and len(lines) > 3:
                lines.insert(1, lines[0])
                lines.insert(4, lines[2])
            f.write("\n".join(lines) + "\n")
    if meta:
        os.makedirs(os.path.join(out, "meta"), exist_ok=True)
        with open(os.path.join(out, "meta", "time.csv"), "w", newline="") as f:
            f.write('"event","experiment time","system time","system time text"\n')
            f.write('"START",%s,%s,"x"\n' % (fmt(0.0), "%.3f" % t0))
            if pause is not None:
                f.write('"PAUSE",%s,%s,"x"\n' % (fmt(pause[0]), "%.3f" % (t0 + pause[0])))
                f.write('"START",%s,%s,"x"\n' % (fmt(pause[0]), "%.3f" % (t0 + pause[0] + pause[1])))
        with open(os.path.join(out, "meta", "device.csv"), "w", newline="") as f:
            f.write('"property","value"\n"deviceModel","test phone"\n"deviceBrand","aigd"\n')


if __name__ == "__main__":
    main(sys.argv[1:])
