"""mocap_refine: a Python capture station's client for mocap-refine-server.

    import mocap_refine
    with mocap_refine.Session("127.0.0.1:50051", skeleton="lower6", rate_hz=30) as session:
        session.send(pose, capture_time_us=t_us)      # J x 3 metres, list or numpy array
        for frame in session.poll():                  # RefinedFrame: positions_m, angles_deg, ...
            ...
    mocap_refine.describe_skeletons("127.0.0.1:50051").skeletons

Needs Debian's python3-grpcio and python3-protobuf (numpy optional); the gRPC
stubs in _proto/ come from proto/ (python/generate_stubs.py). Errors of the
server are RefinerError with .code (grpc.StatusCode) and .details.
"""
from .session import RETRYABLE, Description, Session, describe_skeletons
from .types import (Bone, Opened, RefinedFrame, RefinerError, SkeletonDescription, Summary,
                    method_names, method_to_proto, split_servers)

__all__ = ["Bone", "Description", "Opened", "RETRYABLE", "RefinedFrame", "RefinerError",
           "Session", "SkeletonDescription", "Summary", "describe_skeletons", "method_names",
           "method_to_proto", "split_servers"]
