#!/usr/bin/env python3
"""Builds a Sensor Logger export from a canonical aigd session, following the app's documented
layout (awesome-sensor-logger UNITS.md, CROSSPLATFORM.md): one CSV per sensor with `time`
(Unix epoch ns) and `seconds_elapsed`, axes written z,y,x; Accelerometer.csv without gravity
plus Gravity.csv (iOS) or also TotalAcceleration.csv (Android); iOS signs negated on every
acceleration and gravity axis unless standardised; Location.csv from gps.csv; Pedometer.csv
from steps; Metadata.csv; Camera/<epoch ms>.mp4 from the session's video.

usage: make_sensorlogger.py SESSION_DIR OUT_DIR PLATFORM [options]
  PLATFORM            ios or android
  --standardised S    yes, no, or absent (no column in Metadata.csv); default no
  --no-metadata       write no Metadata.csv
  --mag-every N       keep every N-th magnetometer row (its own, slower clock)
  --camera            copy the session's video to Camera/<video start ms>.mp4
  --orientation       write Orientation.csv: the device-to-world (east, north, up) quaternion
                      from 1 s averages of gravity and the magnetometer (TRIAD), as an OS
                      fusion would give on a calm walk, and yaw (radians, the platform's sense)
  --orientation-yaw-error DEG
                      with --orientation: turn its heading by DEG·sin(2π·t / 40 s), as an OS
                      fusion misled by a disturbed field would
  --timed-metadata MS with --camera: add the timed-metadata track (add_timed_metadata.py) and
                      name the file MS milliseconds before the video's real start, as the app
                      names it at the session start
  --no-magnetometer   write no Magnetometer.csv (the sensor left off)
  --only-total        write only Gyroscope.csv and TotalAcceleration.csv (plus what other
                      options add), as some exports hold
  --mag-scale F       multiply the magnetometer by F (a badly calibrated one: 0.3 gives 15 µT)
  --legacy            the 2021 app's layout: header time,z,y,x without seconds_elapsed
  --gyro-upsample N   write N gyroscope rows per source row, linearly interpolated (a 500 Hz
                      gyroscope beside 100 Hz sensors, as on a Samsung phone)
  --repeat-location   repeat the first Location.csv row, and add one row back in time
  --no-gravity        write no Gravity.csv (the gravity sensor left off)
  --raw-accelerometer also write AccelerometerUncalibrated.csv: acceleration with gravity in g,
                      with the platform's signs, as iOS writes it without standardisation
  --metadata-2021 TIME
                      write the 2021 app's Metadata.csv instead: `version,device name,recording
                      time,platform` and `2,iPhone,TIME,PLATFORM`, TIME as that app wrote it
                      (YYYY-MM-DD_hh-mm-ss with the month counted from 0, e.g. 2021-00-12_21-15-35)
"""
import argparse
import csv
import json
import math
import os
import shutil
import subprocess
import sys


def unit(v):
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def quat_from_rows(r0, r1, r2):
    """(w, x, y, z) of the rotation whose matrix has rows r0, r1, r2 (device -> world)."""
    m = [r0, r1, r2]
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        return [0.25 * s, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s]
    if m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2
        return [(m[2][1] - m[1][2]) / s, 0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s]
    if m[1][1] > m[2][2]:
        s = math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2
        return [(m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s]
    s = math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2
    return [(m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s]


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("src")
    ap.add_argument("out")
    ap.add_argument("platform", choices=["ios", "android"])
    ap.add_argument("--standardised", choices=["yes", "no", "absent"], default="no")
    ap.add_argument("--no-metadata", dest="metadata", action="store_false")
    ap.add_argument("--mag-every", type=int, default=1)
    ap.add_argument("--camera", action="store_true")
    ap.add_argument("--orientation", action="store_true")
    ap.add_argument("--orientation-yaw-error", type=float, default=0.0, dest="yaw_error")
    ap.add_argument("--timed-metadata", type=int, dest="early_ms")
    ap.add_argument("--no-magnetometer", dest="with_mag", action="store_false")
    ap.add_argument("--only-total", action="store_true")
    ap.add_argument("--mag-scale", type=float, default=1.0)
    ap.add_argument("--legacy", action="store_true")
    ap.add_argument("--gyro-upsample", type=int, default=1, dest="gyro_up")
    ap.add_argument("--repeat-location", action="store_true")
    ap.add_argument("--no-gravity", dest="gravity", action="store_false")
    ap.add_argument("--raw-accelerometer", action="store_true")
    ap.add_argument("--metadata-2021", dest="metadata_2021")
    a = ap.parse_args(argv)
    src, out, platform, standardised, metadata = a.src, a.out, a.platform, a.standardised, a.metadata
    mag_every, camera, early_ms, orientation = a.mag_every, a.camera, a.early_ms, a.orientation
    with_mag, only_total, mag_scale, legacy = a.with_mag, a.only_total, a.mag_scale, a.legacy
    gyro_up, repeat_location = a.gyro_up, a.repeat_location
    os.makedirs(out, exist_ok=True)
    rows = list(csv.DictReader(open(os.path.join(src, "sensors.csv"))))
    t = [float(r["time"]) for r in rows]
    ns = [int(round(x * 1e6)) * 1000 for x in t]
    t0 = ns[0]
    acc = [[float(r[k]) for k in ("ax", "ay", "az")] for r in rows]
    # Gravity: a centred moving average over about 1 s; the rest is "user" acceleration.
    rate = (len(t) - 1) / (t[-1] - t[0])
    half = max(1, int(round(rate / 2)))
    grav = []
    for j in range(len(acc)):
        lo, hi = max(0, j - half), min(len(acc), j + half + 1)
        grav.append([sum(a[k] for a in acc[lo:hi]) / (hi - lo) for k in range(3)])
    user = [[a[k] - g[k] for k in range(3)] for a, g in zip(acc, grav)]
    flip = platform == "ios" and standardised != "yes"
    s = -1.0 if flip else 1.0

    def write(name, cols, values, every=1, times=None):
        times = ns if times is None else times
        with open(os.path.join(out, name), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["time"] + ([] if legacy else ["seconds_elapsed"]) + cols)
            for j in range(0, len(times), every):
                elapsed = [] if legacy else [repr((times[j] - t0) / 1e9)]
                w.writerow([times[j]] + elapsed + [repr(v) for v in values[j]])

    zyx = lambda v: [v[2], v[1], v[0]]
    if not only_total:
        write("Accelerometer.csv", ["z", "y", "x"], [zyx([s * x for x in u]) for u in user])
        if a.gravity:
            write("Gravity.csv", ["z", "y", "x"], [zyx([s * x for x in g]) for g in grav])
    if a.raw_accelerometer:
        write("AccelerometerUncalibrated.csv", ["z", "y", "x"], [zyx([s * x / 9.80665 for x in v]) for v in acc])
    if platform == "android" or only_total:
        write("TotalAcceleration.csv", ["z", "y", "x"], [zyx([s * x for x in a]) for a in acc])
    gyr = [[float(r[k]) for k in ("gx", "gy", "gz")] for r in rows]
    if gyro_up > 1:
        gt, gv = [], []
        for j in range(len(ns) - 1):
            for q in range(gyro_up):
                f = q / gyro_up
                gt.append(ns[j] + int(round((ns[j + 1] - ns[j]) * f / 1000)) * 1000)
                gv.append([a + (b - a) * f for a, b in zip(gyr[j], gyr[j + 1])])
        gt.append(ns[-1])
        gv.append(gyr[-1])
        write("Gyroscope.csv", ["z", "y", "x"], [zyx(g) for g in gv], times=gt)
    else:
        write("Gyroscope.csv", ["z", "y", "x"], [zyx(g) for g in gyr])
    if with_mag and "mx" in rows[0]:
        write("Magnetometer.csv", ["z", "y", "x"],
              [zyx([mag_scale * float(r[k]) for k in ("mx", "my", "mz")]) for r in rows], mag_every)
    if "steps" in rows[0]:
        write("Pedometer.csv", ["steps"], [[int(float(r["steps"]))] for r in rows])
    gps = os.path.join(src, "gps.csv")
    if os.path.exists(gps):
        with open(os.path.join(out, "Location.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["time", "seconds_elapsed", "bearingAccuracy", "speedAccuracy", "verticalAccuracy",
                        "horizontalAccuracy", "speed", "bearing", "altitude", "longitude", "latitude"])
            loc = []
            for r in csv.DictReader(open(gps)):
                n = int(round(float(r["time"]) * 1e6)) * 1000
                loc.append([n, (n - t0) / 1e9, -1, -1, 3.0, r["accuracy_m"], -1, -1, 10.0, r["lon"], r["lat"]])
            if repeat_location and len(loc) > 3:
                # The OS re-delivers its first fix, and a late fix arrives out of order.
                loc.insert(1, loc[0])
                loc.insert(4, loc[2])
            w.writerows(loc)
    if orientation:
        mag = [[float(r[k]) for k in ("mx", "my", "mz")] for r in rows]
        quats, yaws = [], []
        for j in range(len(rows)):
            lo, hi = max(0, j - half), min(len(rows), j + half + 1)
            m = [sum(v[k] for v in mag[lo:hi]) / (hi - lo) for k in range(3)]
            up = unit(grav[j])
            east = unit(cross(m, up))
            north = cross(up, east)
            e = math.radians(a.yaw_error) * math.sin(2 * math.pi * (t[j] - t[0]) / 40.0)
            east, north = ([math.cos(e) * x - math.sin(e) * y for x, y in zip(east, north)],
                           [math.sin(e) * x + math.cos(e) * y for x, y in zip(east, north)])
            quats.append(quat_from_rows(east, north, up))
            # Yaw of the device's y axis: clockwise from north on Android, counter-clockwise on iOS.
            h = math.atan2(east[1], north[1])
            yaws.append(-h if platform == "ios" else h)
        write("Orientation.csv", ["qz", "qy", "qx", "qw", "roll", "pitch", "yaw"],
              [[q[3], q[2], q[1], q[0], 0.0, 0.0, y] for q, y in zip(quats, yaws)])
    if a.metadata_2021:
        with open(os.path.join(out, "Metadata.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["version", "device name", "recording time", "platform"])
            w.writerow(["2", "iPhone", a.metadata_2021, platform])
    elif metadata:
        cols = ["version", "device name", "recording epoch time", "recording time", "recording timezone",
                "platform", "appVersion", "device id", "sensors", "sampleRateMs"]
        vals = ["3", "test phone", str(t0 // 1_000_000), "x", "UTC", platform, "1.40.0", "0",
                "|".join(["TotalAcceleration", "Gyroscope"] if only_total else ["Accelerometer", "Gravity", "Gyroscope"])
                + ("|Magnetometer" if with_mag else ""), "10"]
        if standardised != "absent":
            cols.append("standardisation")
            vals.append("true" if standardised == "yes" else "false")
        with open(os.path.join(out, "Metadata.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(cols)
            w.writerow(vals)
    if camera:
        meta = json.load(open(os.path.join(src, "session.json")))
        v = meta["video"]
        os.makedirs(os.path.join(out, "Camera"), exist_ok=True)
        ms = int(round(v["start_time"] * 1000))
        if early_ms is None:
            shutil.copy(os.path.join(src, v["path"]), os.path.join(out, "Camera", f"{ms}.mp4"))
        else:
            here = os.path.dirname(os.path.abspath(__file__))
            subprocess.run([sys.executable, os.path.join(here, "add_timed_metadata.py"),
                            os.path.join(src, v["path"]), os.path.join(out, "Camera", f"{ms - early_ms}.mp4"),
                            str(int(round(v["start_time"] * 1e9))), "3"], check=True)


if __name__ == "__main__":
    main(sys.argv[1:])
