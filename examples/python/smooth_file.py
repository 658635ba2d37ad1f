"""Smooth a TUM trajectory file (timestamp tx ty tz qx qy qz qw) with posefair.

  python3 smooth_file.py IN.txt OUT.txt [--server HOST:PORT] [--cutoff HZ]

Without --server it starts its own posefair-server (posefair.local()); without --cutoff the
strength is chosen from the data (the default mode). Prints what was chosen.
"""
import argparse

import numpy as np

import posefair


def read_tum(path):
    rows = np.loadtxt(path, comments="#", ndmin=2)
    if rows.shape[1] != 8:
        raise ValueError(f"{path}: {rows.shape[1]} columns, not the 8 of "
                         "'timestamp tx ty tz qx qy qz qw'")
    # TUM writes the quaternion scalar last; posefair takes it scalar first.
    return rows[:, 0], rows[:, 1:4], rows[:, [7, 4, 5, 6]]


def write_tum(path, t, position, orientation):
    rows = np.c_[t, position, orientation[:, [1, 2, 3, 0]]]
    np.savetxt(path, rows, fmt="%.9f", header="timestamp tx ty tz qx qy qz qw")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("input")
    parser.add_argument("output")
    parser.add_argument("--server", help="HOST:PORT (default: a local server)")
    parser.add_argument("--cutoff", type=float, help="both curves' cutoff in Hz")
    args = parser.parse_args()

    t, position, orientation = read_tum(args.input)
    options = {}
    if args.cutoff:
        options = {"position_cutoff_hz": args.cutoff, "orientation_cutoff_hz": args.cutoff}
    with (posefair.connect(args.server) if args.server else posefair.local()) as client:
        try:
            r = client.smooth(t, position=position, orientation=orientation, **options)
        except posefair.Error as e:  # the code, and the server's message naming the frame
            raise SystemExit(f"{args.input}: {e}")
    write_tum(args.output, r.time, r.position, r.orientation)
    d = r.diagnostics
    print(f"{args.input}: {d.frames} frames; position {d.position.cutoff_hz:.2f} Hz "
          f"({d.position.weight_choice.name}), rms correction {d.position.rms_correction * 1e3:.2f} mm; "
          f"orientation {d.orientation.cutoff_hz:.2f} Hz, "
          f"rms correction {np.degrees(d.orientation.rms_correction):.3f} deg")


if __name__ == "__main__":
    main()
