"""Smooth every TUM trajectory in a folder, several calls at a time, into another folder.

  python3 smooth_folder.py IN_DIR OUT_DIR [--server HOST:PORT] [--jobs 4]

Each file is one call (the server smooths calls in parallel on its cores; against a Kubernetes
Service the calls are balanced over its pods). A file that fails is reported with the server's
message and the others go on; the exit code says whether any failed.
"""
import argparse
import concurrent.futures
import os
import sys

import posefair
from smooth_file import read_tum, write_tum


def smooth_one(client, source, target):
    t, position, orientation = read_tum(source)
    r = client.smooth(t, position=position, orientation=orientation)
    write_tum(target, r.time, r.position, r.orientation)
    return r.diagnostics.frames


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("input_dir")
    parser.add_argument("output_dir")
    parser.add_argument("--server", help="HOST:PORT (default: a local server)")
    parser.add_argument("--jobs", type=int, default=4)
    args = parser.parse_args()

    names = sorted(n for n in os.listdir(args.input_dir) if n.endswith(".txt"))
    os.makedirs(args.output_dir, exist_ok=True)
    failed = 0
    with (posefair.connect(args.server) if args.server else posefair.local()) as client, \
            concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        jobs = {pool.submit(smooth_one, client, os.path.join(args.input_dir, n),
                            os.path.join(args.output_dir, n)): n for n in names}
        for job in concurrent.futures.as_completed(jobs):
            try:
                print(f"{jobs[job]}: {job.result()} frames")
            except (posefair.Error, ValueError) as e:
                failed += 1
                print(f"{jobs[job]}: {e}", file=sys.stderr)
    print(f"{len(names) - failed} of {len(names)} files smoothed into {args.output_dir}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
