"""The smallest complete Python capture station: opens a session on the first
server of the list that answers, streams 30 Hz frames, reads the refined ones
and, when a server is lost, resumes on the next from the last checkpoint.

    PYTHONPATH=python python3 docs/examples/station.py HOST:PORT[,HOST:PORT...] [SECONDS]
"""
import math
import sys
import time

import mocap_refine


def sensor_pose(t):
    """Stands in for the body-tracking SDK: lower6 joints in metres, knees swinging."""
    swing = 0.05 * math.sin(2 * math.pi * t)
    return [[-0.1, 0.9, 0.0], [-0.1, 0.5, swing], [-0.1, 0.1, 0.0],
            [0.1, 0.9, 0.0], [0.1, 0.5, -swing], [0.1, 0.1, 0.0]]


def show(frame):
    if frame.sequence % 30 == 0:
        angles = " ".join("%.1f" % a for a in frame.angles_deg)
        print("frame %d, angles (deg): %s" % (frame.sequence, angles), flush=True)


def main(servers="127.0.0.1:50051", seconds="3"):
    frames = round(float(seconds) * 30)
    try:
        session = mocap_refine.Session(servers, skeleton="lower6", method="default", rate_hz=30,
                                       checkpoint_interval_frames=30)  # resume repeats <= 1 s
        refined = 0
        start = time.monotonic()
        for k in range(frames):
            time.sleep(max(0.0, start + k / 30 - time.monotonic()))
            session.send(sensor_pose(k / 30), capture_time_us=round(k * 1e6 / 30))
            for frame in session.poll():  # the results that arrived meanwhile
                refined += 1
                show(frame)
        session.close()  # the last results, then the summary
        for frame in session:
            refined += 1
            show(frame)
    except mocap_refine.RefinerError as error:  # .code, .details: the server's status
        print(error, file=sys.stderr)
        return 1
    print("station: %d frames sent, %d refined, resumed %d time(s), finished on %s"
          % (frames, refined, session.reconnects, session.server))
    return 0 if refined == frames else 1


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
