"""Stream a live tracker to posefair and print each smoothed frame as it becomes final.

  python3 live_stream.py [--server HOST:PORT] [--seconds 3] [--lag 0.05]

The tracker here is a Python generator that yields one noisy frame every 10 ms (100 Hz), as a
capture loop would; posefair sends each frame back smoothed, exactly once and in order, about
`--lag` seconds after it arrived.
"""
import argparse
import time

import numpy as np

import posefair


def tracker(seconds, rate=100.0, seed=0):
    """A headset moving on a circle, with 2 mm of noise, in real time."""
    rng = np.random.default_rng(seed)
    start = time.monotonic()
    for i in range(int(seconds * rate)):
        t = i / rate
        time.sleep(max(0.0, start + t - time.monotonic()))
        p = np.array([np.cos(t), np.sin(t), 1.6]) + rng.normal(0, 0.002, 3)
        yaw = t / 2
        q = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        yield posefair.Track(t, position=p, orientation=q)  # one frame


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--server", help="HOST:PORT (default: a local server)")
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--lag", type=float, default=0.05)
    args = parser.parse_args()

    frames = 0
    with (posefair.connect(args.server) if args.server else posefair.local()) as client:
        stream = client.stream(tracker(args.seconds), track_names=["hmd"],
                               lag_seconds=args.lag, position_cutoff_hz=5.0)
        for out in stream:
            hmd = out["hmd"]
            for t, p in zip(hmd.time, hmd.position):
                frames += 1
                if frames % 50 == 0:
                    print(f"t={t:6.2f} s  x={p[0]:+.4f} y={p[1]:+.4f} z={p[2]:+.4f}")
        stats = stream.stats.tracks[0]
    print(f"{frames} frames back of {stats.frames_in} sent; "
          f"solve {stats.solve_seconds_per_frame * 1e6:.0f} us per frame")


if __name__ == "__main__":
    main()
