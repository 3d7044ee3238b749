#!/usr/bin/env python3
"""Builds zip exports for the import tests, including hostile ones.

usage:
  make_zip.py folder ZIP DIR [PREFIX]       every file of DIR, under PREFIX/ when given
  make_zip.py add ZIP NAME TEXT             append an entry NAME with TEXT
  make_zip.py evil ZIP KIND                 KIND: dotdot, absolute, symlink, many, bomb, liar (a bomb whose headers understate its size),
                                            overlap (200 central-directory entries sharing one 32 MB entry's data)
"""
import os
import stat
import sys
import zipfile


def main(cmd, path, *args):
    if cmd == "folder":
        root, prefix = args[0], (args[1] + "/" if len(args) > 1 else "")
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
            for dirpath, _, files in os.walk(root):
                for f in sorted(files):
                    full = os.path.join(dirpath, f)
                    rel = os.path.relpath(full, root).replace(os.sep, "/")
                    z.write(full, prefix + rel)
    elif cmd == "add":
        with zipfile.ZipFile(path, "a", zipfile.ZIP_DEFLATED) as z:
            z.writestr(args[0], args[1])
    elif cmd == "evil":
        kind = args[0]
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
            if kind not in ("liar", "overlap"):
                z.writestr("Accelerometer.csv", "\"Time (s)\",\"X (m/s^2)\",\"Y (m/s^2)\",\"Z (m/s^2)\"\n")
            if kind == "dotdot":
                z.writestr("../evil.csv", "x")
            elif kind == "absolute":
                z.writestr("/tmp/aigd-evil.csv", "x")
            elif kind == "symlink":
                info = zipfile.ZipInfo("Gyroscope.csv")
                info.create_system = 3
                info.external_attr = (stat.S_IFLNK | 0o777) << 16
                z.writestr(info, "/etc/passwd")
            elif kind == "many":
                for i in range(50):
                    z.writestr(f"f{i}.csv", "x")
            elif kind == "bomb":
                z.writestr("Gyroscope.csv", b"0" * (64 << 20))
            elif kind == "liar":
                z.writestr("Accelerometer.csv", b"0" * (64 << 20))
            elif kind == "overlap":
                z.writestr("Gyroscope.csv", b"0" * (32 << 20))
            else:
                sys.exit(f"unknown kind {kind}")
        if kind == "liar":
            # Claim 100 bytes for the 64 MB entry, in its local header and the central directory.
            data = bytearray(open(path, "rb").read())
            for sig, field in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):
                at = 0
                while (at := data.find(sig, at)) >= 0:
                    name_len = int.from_bytes(data[at + (26 if sig == b"PK\x03\x04" else 28):][:2], "little")
                    name_at = at + (30 if sig == b"PK\x03\x04" else 46)
                    if data[name_at:name_at + name_len] == b"Accelerometer.csv":
                        data[at + field:at + field + 4] = (100).to_bytes(4, "little")
                    at += 4
            open(path, "wb").write(data)
        if kind == "overlap":
            # Every extra central-directory entry points at the one local entry (its data is
            # read again for each): 200 x 32 MB from 32 KB.
            data = bytearray(open(path, "rb").read())
            cd = data.find(b"PK\x01\x02")
            eocd = data.rfind(b"PK\x05\x06")
            record = bytes(data[cd:eocd])
            extra = b"".join(record.replace(b"Gyroscope.csv", f"overlap{i:02d}.csv".encode()[:13].ljust(13, b"_"))
                             for i in range(200))
            tail = bytearray(data[eocd:])
            n = 1 + 200
            tail[8:10] = n.to_bytes(2, "little")
            tail[10:12] = n.to_bytes(2, "little")
            tail[12:16] = (len(record) + len(extra)).to_bytes(4, "little")
            open(path, "wb").write(bytes(data[:eocd]) + extra + bytes(tail))
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    main(*sys.argv[1:])
