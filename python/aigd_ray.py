#!/usr/bin/env python3
"""Ingest sessions on a Ray cluster, one Ray task per session, then split them into a dataset.

    python/aigd_ray.py --address HOST:PORT --work WORK -o DATASET SESSION_DIR...

Each task runs `aigd ingest SESSION_DIR -o WORK --jobs 1` on whichever node Ray gives it, so
every node needs the aigd binary (--aigd, the same path everywhere) and the session
directories and WORK on a shared file system, under the same paths (docs/distributed.md).
A task that fails, or whose worker or node dies, is retried (--retries): ingest is a pure
function of the session and the flags, and a rerun finds finished work dirs up to date, so a
retry gives the same bytes. When every session is in, `aigd split WORK -o DATASET` runs here.

Progress goes to stderr, one line per finished session; the exit status is 0 only when every
session and the split succeeded.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import time


def parse_args(argv):
    p = argparse.ArgumentParser(
        description="aigd ingest on a Ray cluster, one task per session, then aigd split."
    )
    p.add_argument("--address", required=True, help="the Ray cluster, HOST:PORT of its head (or 'auto')")
    p.add_argument("--work", required=True, help="the work directory, on storage every node shares")
    p.add_argument("-o", "--out", required=True, help="the dataset directory aigd split writes")
    p.add_argument("sessions", nargs="+", help="session directories (aigd-session/1)")
    p.add_argument(
        "--aigd",
        default=shutil.which("aigd"),
        help="the aigd binary, at this path on every node (default: aigd on the PATH here)",
    )
    p.add_argument("--num-cpus", type=float, default=1.0, help="CPUs Ray reserves per task (default 1)")
    p.add_argument(
        "--retries",
        type=int,
        default=3,
        help="times a task is retried after it fails or its worker dies (default 3)",
    )
    p.add_argument(
        "--ingest-arg",
        action="append",
        default=[],
        metavar="ARG",
        help="an extra argument for every aigd ingest (repeat it: --ingest-arg=--crop)",
    )
    p.add_argument(
        "--split-arg",
        action="append",
        default=[],
        metavar="ARG",
        help="an extra argument for aigd split (repeat it)",
    )
    p.add_argument("--force", action="store_true", help="replace an existing DATASET")
    a = p.parse_args(argv)
    if not a.aigd:
        p.error("no aigd on the PATH: pass --aigd /path/to/aigd")
    a.aigd = os.path.abspath(a.aigd)
    a.work = os.path.abspath(a.work)
    a.out = os.path.abspath(a.out)
    a.sessions = [os.path.abspath(s) for s in a.sessions]
    for s in a.sessions:
        if not os.path.isfile(os.path.join(s, "session.json")):
            p.error(f"{s}: no session.json: expected an aigd-session/1 directory")
    if a.retries < 0:
        p.error(f"--retries is {a.retries}: expected 0 or more")
    if not a.num_cpus > 0:
        p.error(f"--num-cpus is {a.num_cpus}: expected more than 0")
    return a


def ingest_one(aigd, session, work, extra):
    """One session into WORK on this node: the aigd ingest report of it, as a dict."""
    import socket

    cmd = [aigd, "ingest", session, "-o", work, "--jobs", "1", "--json", *extra]
    # Its own process group, so that it can be stopped with all it started; a worker killed
    # under it leaves it running to its end, and the retry waits on its session lock.
    r = subprocess.run(cmd, capture_output=True, text=True, start_new_session=True)
    if r.returncode != 0:
        # An exception: Ray retries it (retry_exceptions).
        raise RuntimeError(
            f"{' '.join(cmd)} exited with {r.returncode} on {socket.gethostname()}:\n{r.stderr.strip()}"
        )
    rep = json.loads(r.stdout)["sessions"][0]
    rep["node"] = socket.gethostname()
    rep["pid"] = os.getpid()
    return rep


def main(argv=None):
    a = parse_args(sys.argv[1:] if argv is None else argv)
    import ray

    ray.init(address=a.address, logging_level="WARNING", log_to_driver=False)
    task = ray.remote(num_cpus=a.num_cpus, max_retries=a.retries, retry_exceptions=True)(ingest_one)
    started = time.monotonic()
    pending = {task.remote(a.aigd, s, a.work, a.ingest_arg): s for s in a.sessions}
    n, done, failed = len(pending), 0, []
    print(f"aigd_ray: {n} sessions on {a.address}, {a.num_cpus:g} CPU each, {a.retries} retries", file=sys.stderr, flush=True)
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            session = pending.pop(ref)
            done += 1
            try:
                rep = ray.get(ref)
                line = f"{rep['session_id']}: {rep['status']}, {rep['frames']} frames (pid {rep['pid']} on {rep['node']})"
            except Exception as e:  # the task's last attempt failed
                failed.append(session)
                line = f"{session}: FAILED after {a.retries} retries: {str(e).strip().splitlines()[-1]}"
            print(f"[{done}/{n} {time.monotonic() - started:6.1f} s] {line}", file=sys.stderr, flush=True)
    ray.shutdown()
    if failed:
        print(f"aigd_ray: {len(failed)} of {n} sessions failed; no split", file=sys.stderr)
        return 1
    cmd = [a.aigd, "split", a.work, "-o", a.out, *a.split_arg] + (["--force"] if a.force else [])
    print(f"aigd_ray: {' '.join(cmd)}", file=sys.stderr, flush=True)
    return subprocess.run(cmd).returncode


if __name__ == "__main__":
    sys.exit(main())
