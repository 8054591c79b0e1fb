#!/usr/bin/env python3
"""Replays a joint-position CSV to mocap-refine-server as a capture station would,
and writes the refined positions as CSV.

    PYTHONPATH=python python3 python/examples/replay_csv.py walk.csv \\
        --server 127.0.0.1:50051 --method default --output refined.csv

The CSV is the project's (docs/formats.md): time_s first, then <Joint>_x, _y, _z
and optionally _confidence per joint, any column order; the skeleton is the
built-in whose joints the header names (or --skeleton). Frames are paced by
time_s unless --as_fast_as_possible.
"""
import argparse
import csv
import sys
import time

import mocap_refine


def read_csv(path):
    """(joint names, [(time_us, {joint: [x, y, z]}, {joint: confidence})])."""
    with open(path, newline="") as f:
        rows = csv.reader(f)
        header = [name.strip() for name in next(rows)]
        if not header or header[0] != "time_s":
            raise ValueError("%s: the header must start with time_s" % path)
        columns = []
        joints = []
        for name in header[1:]:
            joint, _, component = name.rpartition("_")
            if component not in ("x", "y", "z", "confidence") or not joint:
                raise ValueError("%s: column %r is not <Joint>_x/_y/_z/_confidence" % (path, name))
            columns.append((joint, component))
            if joint not in joints:
                joints.append(joint)
        frames = []
        for line, row in enumerate(rows, start=2):
            if not row or not "".join(row).strip():
                continue
            if len(row) != len(header):
                raise ValueError("%s:%d: expected %d fields, got %d"
                                 % (path, line, len(header), len(row)))
            positions = {joint: [0.0, 0.0, 0.0] for joint in joints}
            confidences = {joint: 1.0 for joint in joints}
            for (joint, component), field in zip(columns, row[1:]):
                value = float(field)
                if component == "confidence":
                    confidences[joint] = value
                else:
                    positions[joint]["xyz".index(component)] = value
            frames.append((round(float(row[0]) * 1e6), positions, confidences))
    if not frames:
        raise ValueError("%s: no rows after the header" % path)
    return joints, frames


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv")
    parser.add_argument("--server", default="127.0.0.1:50051", help="HOST:PORT[,HOST:PORT...]")
    parser.add_argument("--skeleton", help="built-in skeleton (default: from the header)")
    parser.add_argument("--method", default="default")
    parser.add_argument("--output", help="refined positions as CSV")
    parser.add_argument("--as_fast_as_possible", action="store_true")
    args = parser.parse_args(argv)

    joints, frames = read_csv(args.csv)
    skeletons = mocap_refine.describe_skeletons(args.server.split(",")[0]).skeletons
    if args.skeleton:
        matching = [s for s in skeletons if s.name == args.skeleton]
    else:
        matching = [s for s in skeletons if sorted(s.joint_names) == sorted(joints)]
    if not matching:
        print("replay_csv: %s matches no built-in skeleton (%s); pass --skeleton"
              % (args.csv, ", ".join(s.name for s in skeletons)), file=sys.stderr)
        return 2
    skeleton = matching[0]
    missing = [j for j in skeleton.joint_names if j not in joints]
    if missing:
        print("replay_csv: %s has no columns for %s of %s"
              % (args.csv, ", ".join(missing), skeleton.name), file=sys.stderr)
        return 2

    rate_hz = (len(frames) - 1) * 1e6 / (frames[-1][0] - frames[0][0]) if len(frames) > 1 else 30
    refined = []
    with mocap_refine.Session(args.server, skeleton=skeleton.name, method=args.method,
                              rate_hz=rate_hz) as session:
        start = time.monotonic()
        for time_us, positions, confidences in frames:
            if not args.as_fast_as_possible:
                time.sleep(max(0.0, start + (time_us - frames[0][0]) * 1e-6 - time.monotonic()))
            session.send([positions[j] for j in skeleton.joint_names],
                         [confidences[j] for j in skeleton.joint_names], capture_time_us=time_us)
            refined.extend(session.poll())
        summary = session.close()
        refined.extend(session)
    print("replayed %d frames of %s (%s) to %s: method %s, %d refined, %d resumes"
          % (len(frames), args.csv, skeleton.name, session.server, session.opened.method_name,
             summary.frames_refined, session.reconnects))
    if args.output:
        with open(args.output, "w") as f:
            f.write(",".join(["time_s"] + ["%s_%s" % (j, c) for j in skeleton.joint_names
                                           for c in "xyz"]) + "\n")
            for frame in refined:
                values = [v for xyz in frame.positions_m for v in xyz]
                f.write("%d.%06d," % divmod(frame.capture_time_us, 1000000)
                        + ",".join("%.6f" % v for v in values) + "\n")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except mocap_refine.RefinerError as error:
        print("replay_csv: %s" % error, file=sys.stderr)
        sys.exit(1)
    except (OSError, ValueError) as error:
        print("replay_csv: %s" % error, file=sys.stderr)
        sys.exit(2)
