#!/usr/bin/env python3
"""Many stations on one asyncio loop (grpc.aio over the package's stubs): round trip.

    PYTHONPATH=python python3 python/benchmarks/many_stations_asyncio.py \\
        --server 127.0.0.1:50051 --sessions 300 --rate 30 --duration_s 30

The same load as many_stations.py (one frame per session per period, phases
spread evenly, open-loop round trip from the intended send time to the
result's arrival) without the threads of mocap_refine.Session: one event loop,
one channel, one coroutine sending and one reading per session. No resume:
this measures the transport's cost, not the failover.
"""
import argparse
import asyncio
import json
import sys
import time

import grpc

from mocap_refine._proto import refiner_pb2 as pb
from mocap_refine._proto import refiner_pb2_grpc as pb_grpc
from mocap_refine import method_to_proto

from many_stations import percentile, pose


async def station(stub, index, args, start, latency_ms, counts):
    method, bone_lengths = method_to_proto(args.method)
    queue = asyncio.Queue()
    intended = {}
    period = 1.0 / args.rate
    frames = int(round(args.duration_s * args.rate))
    warmup = int(round(args.warmup_s * args.rate))

    async def requests():
        yield pb.RefineRequest(open=pb.SessionOpen(
            skeleton="lower6", method=method, bone_lengths=bone_lengths,
            nominal_rate_hz=args.rate, seed=index + 1))
        while True:
            item = await queue.get()
            if item is None:
                return
            yield item

    call = stub.Refine(requests())

    async def reader():
        async for response in call:
            if response.WhichOneof("kind") == "result":
                sent = intended.pop(response.result.sequence, None)
                if sent is not None:
                    latency_ms.append((time.monotonic() - sent) * 1e3)

    reading = asyncio.ensure_future(reader())
    loop = asyncio.get_running_loop()
    for k in range(frames):
        when = start + k * period + period * index / args.sessions
        delay = when - loop.time()
        if delay > 0:
            await asyncio.sleep(delay)
        frame = pb.Frame(sequence=k + 1, capture_time_us=int(k * period * 1e6))
        frame.positions_m.extend(v for xyz in pose(k) for v in xyz)
        if k >= warmup:
            intended[k + 1] = when
            counts[0] += 1
        queue.put_nowait(pb.RefineRequest(frame=frame))
    queue.put_nowait(None)
    await reading


async def run(args):
    latency_ms = []
    counts = [0]
    async with grpc.aio.insecure_channel(args.server) as channel:
        await asyncio.wait_for(channel.channel_ready(), 10)
        stub = pb_grpc.RefinerStub(channel)
        loop = asyncio.get_running_loop()
        start = loop.time() + args.ramp_s
        # time.monotonic and loop.time share the clock on Linux (CLOCK_MONOTONIC).
        await asyncio.gather(*(station(stub, i, args, start, latency_ms, counts)
                               for i in range(args.sessions)))
    return sorted(latency_ms), counts[0]


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--server", default="127.0.0.1:50051")
    parser.add_argument("--sessions", type=int, default=300)
    parser.add_argument("--rate", type=float, default=30.0)
    parser.add_argument("--duration_s", type=float, default=30.0)
    parser.add_argument("--ramp_s", type=float, default=2.0)
    parser.add_argument("--warmup_s", type=float, default=2.0)
    parser.add_argument("--method", default="default")
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    if args.server.rsplit(":", 1)[0] not in ("127.0.0.1", "localhost", "[::1]"):
        print("many_stations_asyncio: loopback servers only", file=sys.stderr)
        return 2
    if not (1 <= args.sessions <= 2000 and 0 < args.rate <= 240 and 0 < args.duration_s <= 3600):
        print("many_stations_asyncio: sessions in [1, 2000], rate in (0, 240], duration_s in "
              "(0, 3600]", file=sys.stderr)
        return 2
    latency, counted = asyncio.run(run(args))
    rt = {"p50": percentile(latency, 50), "p90": percentile(latency, 90),
          "p99": percentile(latency, 99), "p999": percentile(latency, 99.9),
          "max": percentile(latency, 100)}
    print("%d sessions at %g Hz for %g s (%s, asyncio): %d frames counted, %d lost; round trip "
          "ms: p50 %.2f  p90 %.2f  p99 %.2f  p99.9 %.2f  max %.2f"
          % (args.sessions, args.rate, args.duration_s, args.method, counted,
             counted - len(latency), rt["p50"], rt["p90"], rt["p99"], rt["p999"], rt["max"]))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"sessions": args.sessions, "rate_hz": args.rate,
                       "duration_s": args.duration_s, "method": args.method,
                       "frames_counted": counted, "frames_lost": counted - len(latency),
                       "round_trip_ms": rt}, f, indent=2)
            f.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
