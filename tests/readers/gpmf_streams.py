#!/usr/bin/env python3
"""Independent reader of a GoPro MP4's GPMF telemetry, for tests of `aigd import gopro`.

Walks the ISO-BMFF boxes to the track whose sample entry is 'gpmd', reads every payload and
prints JSON: per stream key (ACCL, GYRO, MAGN, GPS5) the number of samples, values per sample,
the ORIN string and the per-channel mean of the scaled values as stored (input orientation),
and per payload the GPSF, GPSP and GPSU of the GPS stream.

usage: gpmf_streams.py CLIP.MP4
"""
import json
import struct
import sys


def boxes(b, s, e):
    o = s
    while o + 8 <= e:
        size, kind = struct.unpack(">I4s", b[o:o + 8])
        hdr = 8
        if size == 1:
            size, = struct.unpack(">Q", b[o + 8:o + 16])
            hdr = 16
        elif size == 0:
            size = e - o
        if size < hdr or o + size > e:
            return
        yield kind, o + hdr, o + size
        o += size


def child(b, s, e, kind):
    for k, cs, ce in boxes(b, s, e):
        if k == kind:
            return cs, ce
    raise SystemExit(f"no {kind!r} box")


def gpmd_samples(b):
    moov = child(b, 0, len(b), b"moov")
    for k, s, e in boxes(b, *moov):
        if k != b"trak":
            continue
        stbl = child(b, *child(b, *child(b, s, e, b"mdia"), b"minf"), b"stbl")
        stsd = child(b, *stbl, b"stsd")
        if b[stsd[0] + 12:stsd[0] + 16] != b"gpmd":
            continue
        stsz = child(b, *stbl, b"stsz")
        fixed, n = struct.unpack(">II", b[stsz[0] + 4:stsz[0] + 12])
        sizes = [fixed] * n if fixed else list(struct.unpack(f">{n}I", b[stsz[0] + 12:stsz[0] + 12 + 4 * n]))
        stco = child(b, *stbl, b"stco")
        c, = struct.unpack(">I", b[stco[0] + 4:stco[0] + 8])
        offs = struct.unpack(f">{c}I", b[stco[0] + 8:stco[0] + 8 + 4 * c])
        stsc = child(b, *stbl, b"stsc")
        r, = struct.unpack(">I", b[stsc[0] + 4:stsc[0] + 8])
        runs = [struct.unpack(">III", b[stsc[0] + 8 + 12 * i:stsc[0] + 20 + 12 * i])[:2] for i in range(r)]
        out, i = [], 0
        for ci, off in enumerate(offs):
            per = [p for first, p in runs if first <= ci + 1][-1]
            for _ in range(per):
                if i < n:
                    out.append(b[off:off + sizes[i]])
                    off += sizes[i]
                    i += 1
        return out
    raise SystemExit("no gpmd track")


FMT = {"b": "b", "B": "B", "s": "h", "S": "H", "l": "i", "L": "I", "f": "f", "d": "d", "j": "q", "J": "Q"}


def klv(p):
    o = 0
    while o + 8 <= len(p):
        key, t, ss, rep = struct.unpack(">4scBH", p[o:o + 8])
        if key == b"\0\0\0\0":
            return
        size = ss * rep
        yield key.decode("latin1"), t.decode("latin1"), ss, rep, p[o + 8:o + 8 + size]
        o += 8 + ((size + 3) & ~3)


def values(t, ss, rep, d):
    f = FMT[t]
    n = len(d) // struct.calcsize(f)
    v = struct.unpack(f">{n}{f}", d)
    per = n // rep if rep else 0
    return [list(v[i * per:(i + 1) * per]) for i in range(rep)]


def main():
    b = open(sys.argv[1], "rb").read()
    streams, gps = {}, []
    for p in gpmd_samples(b):
        for key, t, ss, rep, d in klv(p):
            if key != "DEVC":
                continue
            for k2, t2, _, _, strm in klv(d):
                if k2 != "STRM":
                    continue
                meta, data = {}, None
                for k3, t3, ss3, rep3, d3 in klv(strm):
                    if k3 in ("ACCL", "GYRO", "MAGN", "GPS5"):
                        data = (k3, values(t3, ss3, rep3, d3))
                    elif t3 in FMT:
                        meta[k3] = [x for row in values(t3, ss3, rep3, d3) for x in row]
                    elif t3 in ("c", "U"):
                        meta[k3] = d3.decode("latin1").rstrip("\0")
                if data is None:
                    continue
                k, rows = data
                scal = meta.get("SCAL", [1])
                scaled = [[x / (scal[j] if len(scal) > 1 else scal[0]) for j, x in enumerate(r)] for r in rows]
                s = streams.setdefault(k, {"samples": 0, "elems": len(rows[0]) if rows else 0,
                                           "orin": meta.get("ORIN"), "sum": None})
                for r in scaled:
                    s["sum"] = r if s["sum"] is None else [a + x for a, x in zip(s["sum"], r)]
                s["samples"] += len(scaled)
                if k == "GPS5":
                    gps.append({"gpsf": meta.get("GPSF", [None])[0], "gpsp": meta.get("GPSP", [None])[0],
                                "gpsu": meta.get("GPSU"), "fixes": len(rows)})
    for s in streams.values():
        s["mean"] = [x / s["samples"] for x in s.pop("sum")]
    print(json.dumps({"streams": streams, "gps_payloads": gps}))


main()
