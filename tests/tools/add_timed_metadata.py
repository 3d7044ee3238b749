#!/usr/bin/env python3
"""Adds a Sensor Logger style timed-metadata track to an MP4: a QuickTime 'meta' handler track
with an 'mebx' sample entry declaring one key, mdta "sensor_logger.epoch_timestamp" (a
big-endian signed 64-bit integer, well-known type 74), and one sample per video frame holding
that frame's epoch time in ns. ExifTool reads it back as $Mdtasensor_loggerEpoch_timestamp
(the command in awesome-sensor-logger's VIDEO_SYNCHRONIZATION.md), which the tests check.

usage: add_timed_metadata.py IN.mp4 OUT.mp4 EPOCH_NS_OF_FIRST_FRAME [EXTRA_TRAILING_SAMPLES]

The sample times are the video frames' presentation times (read with ffprobe), plus
EXTRA_TRAILING_SAMPLES after the last frame, as the app may write samples for buffers the
encoder drops. The file must have its moov box after mdat (ffmpeg's default).
"""
import struct
import subprocess
import sys

KEY = b"sensor_logger.epoch_timestamp"


def box(kind, payload):
    return struct.pack(">I", 8 + len(payload)) + kind + payload


def full(kind, version, flags, payload):
    return box(kind, struct.pack(">I", (version << 24) | flags) + payload)


def boxes(data, off, end):
    while off < end:
        size, kind = struct.unpack(">I4s", data[off:off + 8])
        hdr = 8
        if size == 1:
            size = struct.unpack(">Q", data[off + 8:off + 16])[0]
            hdr = 16
        elif size == 0:
            size = end - off
        yield kind, off, off + hdr, off + size
        off += size


def main(src, dst, first_ns, extra=0):
    data = open(src, "rb").read()
    top = {k: (o, b, e) for k, o, b, e in boxes(data, 0, len(data))}
    mo, mb, me = top[b"moov"]
    mdat_o = top[b"mdat"][0]
    if mo < mdat_o or me != len(data):
        sys.exit("moov must come last")
    pts = subprocess.run(
        ["ffprobe", "-v", "error", "-select_streams", "v:0", "-show_entries", "frame=pts_time",
         "-of", "csv=p=0", src], check=True, capture_output=True, text=True).stdout.split()
    pts = [float(x) for x in pts]
    step = pts[1] - pts[0]
    times = pts + [pts[-1] + step * (i + 1) for i in range(extra)]
    timescale = 90000
    # The mvhd timescale, for the edit list.
    children = {k: (o, b, e) for k, o, b, e in boxes(data, mb, me)}
    _, mvb, mve = children[b"mvhd"]
    mvhd = bytearray(data[mvb:mve])
    version = mvhd[0]
    movie_ts = struct.unpack(">I", mvhd[12:16] if version == 0 else mvhd[20:24])[0]
    # next_track_ID is the last 4 bytes of mvhd.
    track_id = struct.unpack(">I", mvhd[-4:])[0]
    mvhd[-4:] = struct.pack(">I", track_id + 1)

    samples = [box(struct.pack(">I", 1), struct.pack(">q", first_ns + int(round((t - pts[0]) * 1e9))))
               for t in times]
    ticks = [int(round((t - times[0]) * timescale)) for t in times]
    durs = [b - a for a, b in zip(ticks, ticks[1:])] + [int(round(step * timescale))]
    total = sum(durs)

    keyd = box(b"keyd", b"mdta" + KEY)
    dtyp = box(b"dtyp", struct.pack(">II", 0, 74))
    keys = box(b"keys", box(struct.pack(">I", 1), keyd + dtyp))
    mebx = box(b"mebx", b"\0" * 6 + struct.pack(">H", 1) + keys)
    stsd = full(b"stsd", 0, 0, struct.pack(">I", 1) + mebx)
    stts = full(b"stts", 0, 0, struct.pack(">I", len(durs)) + b"".join(struct.pack(">II", 1, d) for d in durs))
    stsc = full(b"stsc", 0, 0, struct.pack(">I", 1) + struct.pack(">III", 1, len(samples), 1))
    stsz = full(b"stsz", 0, 0, struct.pack(">II", 0, len(samples)) + b"".join(struct.pack(">I", len(s)) for s in samples))

    def trak(chunk_offset):
        stco = full(b"stco", 0, 0, struct.pack(">II", 1, chunk_offset))
        stbl = box(b"stbl", stsd + stts + stsc + stsz + stco)
        dinf = box(b"dinf", full(b"dref", 0, 0, struct.pack(">I", 1) + full(b"url ", 0, 1, b"")))
        minf = box(b"minf", full(b"nmhd", 0, 0, b"") + dinf + stbl)
        hdlr = full(b"hdlr", 0, 0, b"\0" * 4 + b"meta" + b"\0" * 12 + b"Timed Metadata\0")
        mdhd = full(b"mdhd", 0, 0, struct.pack(">IIII", 0, 0, timescale, total) + struct.pack(">HH", 0x55C4, 0))
        mdia = box(b"mdia", mdhd + hdlr + minf)
        movie_dur = int(round(total / timescale * movie_ts))
        tkhd = full(b"tkhd", 0, 1, struct.pack(">IIII", 0, 0, track_id, 0) + struct.pack(">I", movie_dur)
                    + b"\0" * 8 + struct.pack(">hhhh", 0, 0, 0, 0)
                    + struct.pack(">9I", 0x10000, 0, 0, 0, 0x10000, 0, 0, 0, 0x40000000) + struct.pack(">II", 0, 0))
        return box(b"trak", tkhd + mdia)

    rest = b"".join(data[o:e] for k, o, b, e in boxes(data, mb, me) if k != b"mvhd")
    moov_len = 8 + len(mvhd) + 8 + len(rest) + len(trak(0))
    mdat_start = mo + moov_len
    new_moov = box(b"moov", box(b"mvhd", bytes(mvhd)) + rest + trak(mdat_start + 8))
    assert len(new_moov) == moov_len
    new_mdat = box(b"mdat", b"".join(samples))
    open(dst, "wb").write(data[:mo] + new_moov + new_mdat)


if __name__ == "__main__":
    if len(sys.argv) not in (4, 5):
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]) if len(sys.argv) == 5 else 0)
