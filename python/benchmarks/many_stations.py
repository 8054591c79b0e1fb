#!/usr/bin/env python3
"""Many Python stations in one process against one server: round-trip latency.

    PYTHONPATH=python python3 python/benchmarks/many_stations.py --server 127.0.0.1:50051 \\
        --sessions 300 --rate 30 --duration_s 30

Opens --sessions mocap_refine.Session objects (threads: one reader each, plus
gRPC's), spread over --ramp_s, then one sender thread sends every session a
frame at --rate, the sessions' phases spread evenly over the frame period.
The round trip of a frame runs from its intended send time (open loop: a late
sender shows up as latency) to its result reaching the session's on_result
callback. Prints the percentiles and the frames lost (sent, never refined).
Loopback only.
"""
import argparse
import json
import math
import sys
import threading
import time

import mocap_refine


def pose(k):
    swing = 0.05 * math.sin(2 * math.pi * k / 30.0)
    return [[-0.1, 0.9, 0.0], [-0.1, 0.5, swing], [-0.1, 0.1, 0.0],
            [0.1, 0.9, 0.0], [0.1, 0.5, -swing], [0.1, 0.1, 0.0]]


def percentile(sorted_values, p):
    """Nearest rank, as mocap-refine loadtest."""
    if not sorted_values:
        return float("nan")
    rank = max(0, min(len(sorted_values) - 1, math.ceil(p / 100.0 * len(sorted_values)) - 1))
    return sorted_values[rank]


class Station:
    def __init__(self, server, method, rate_hz, index):
        self.intended = {}
        self.latency_ms = []
        self.lock = threading.Lock()
        self.session = mocap_refine.Session(server, skeleton="lower6", method=method,
                                            rate_hz=rate_hz, on_result=self.on_result,
                                            seed=index + 1)

    def on_result(self, frame):
        now = time.monotonic()
        with self.lock:
            sent = self.intended.pop(frame.sequence, None)
        if sent is not None:
            self.latency_ms.append((now - sent) * 1e3)


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--server", default="127.0.0.1:50051")
    parser.add_argument("--sessions", type=int, default=300)
    parser.add_argument("--rate", type=float, default=30.0)
    parser.add_argument("--duration_s", type=float, default=30.0)
    parser.add_argument("--ramp_s", type=float, default=5.0)
    parser.add_argument("--warmup_s", type=float, default=2.0,
                        help="frames sent in the first seconds after the ramp are not counted")
    parser.add_argument("--method", default="default")
    parser.add_argument("--json", help="write the summary here")
    args = parser.parse_args(argv)
    host = args.server.rsplit(":", 1)[0]
    if host not in ("127.0.0.1", "localhost", "[::1]"):
        print("many_stations: loopback servers only", file=sys.stderr)
        return 2
    if not (1 <= args.sessions <= 2000 and 0 < args.rate <= 240 and 0 < args.duration_s <= 3600):
        print("many_stations: sessions in [1, 2000], rate in (0, 240], duration_s in (0, 3600]",
              file=sys.stderr)
        return 2

    stations = []
    ramp_start = time.monotonic()
    for i in range(args.sessions):
        time.sleep(max(0.0, ramp_start + args.ramp_s * i / args.sessions - time.monotonic()))
        stations.append(Station(args.server, args.method, args.rate, i))

    period = 1.0 / args.rate
    frames = int(round(args.duration_s * args.rate))
    warmup_frames = int(round(args.warmup_s * args.rate))
    start = time.monotonic() + 0.1
    sent = 0
    # One sender: every period, every session one frame, phases spread evenly.
    for k in range(frames):
        for i, station in enumerate(stations):
            intended = start + k * period + period * i / len(stations)
            delay = intended - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            if k >= warmup_frames:
                with station.lock:
                    station.intended[k + 1] = intended
            station.session.send(pose(k), capture_time_us=int(k * period * 1e6))
            sent += 1
    send_end = time.monotonic()
    for station in stations:
        station.session.close()
    latency = sorted(v for station in stations for v in station.latency_ms)
    counted = (frames - warmup_frames) * len(stations)
    lost = counted - len(latency)
    summary = {
        "sessions": len(stations), "rate_hz": args.rate, "duration_s": args.duration_s,
        "method": args.method, "frames_sent": sent, "frames_counted": counted,
        "frames_lost": lost, "sender_lag_s": round(send_end - (start + frames * period), 3),
        "round_trip_ms": {"p50": percentile(latency, 50), "p90": percentile(latency, 90),
                          "p99": percentile(latency, 99), "p999": percentile(latency, 99.9),
                          "max": percentile(latency, 100)},
    }
    rt = summary["round_trip_ms"]
    print("%d sessions at %g Hz for %g s (%s): %d frames counted, %d lost; round trip ms: "
          "p50 %.2f  p90 %.2f  p99 %.2f  p99.9 %.2f  max %.2f; sender %.3f s late at the end"
          % (len(stations), args.rate, args.duration_s, args.method, counted, lost, rt["p50"],
             rt["p90"], rt["p99"], rt["p999"], rt["max"], summary["sender_lag_s"]))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(summary, f, indent=2)
            f.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
