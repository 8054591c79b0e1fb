"""The plain objects mocap_refine hands out, and the method names of the CLI.

    method_to_proto("tkf+de_raw")   # (Method.METHOD_TKF_PLUS_DE, BONE_LENGTHS_FROM_RAW)
    frame.positions_m               # J x 3: a list of [x, y, z], or a numpy array (numpy=True)
"""
import collections
import math

from ._proto import refiner_pb2 as pb

try:
    import numpy
except ImportError:
    numpy = None


class RefinerError(Exception):
    """A gRPC status from mocap-refine-server (or the client's own UNAVAILABLE when no
    server could be reached): .code is a grpc.StatusCode, .details the server's message,
    .server the HOST:PORT it came from."""

    def __init__(self, code, details, server=""):
        self.code = code
        self.details = details or ""
        self.server = server
        super().__init__("%s: %s%s" % (code.name, self.details,
                                       " (server %s)" % server if server else ""))


def split_servers(servers):
    """["a:1", "b:2"] from "a:1, b:2" or a list (spaces trimmed, empty parts dropped)."""
    parts = servers.split(",") if isinstance(servers, str) else list(servers)
    return [part.strip() for part in parts if part.strip()]


# The method names of core/pipeline/method_names.cc: name -> (Method, BoneLengthSource).
_M = pb.Method
_B = pb.BoneLengthSource
_METHODS = {
    "raw": (_M.METHOD_RAW, _B.BONE_LENGTHS_FROM_FILTER),
    "kf": (_M.METHOD_KF, _B.BONE_LENGTHS_FROM_FILTER),
    "ekf": (_M.METHOD_EKF, _B.BONE_LENGTHS_FROM_FILTER),
    "ukf": (_M.METHOD_UKF, _B.BONE_LENGTHS_FROM_FILTER),
    "tkf": (_M.METHOD_TKF, _B.BONE_LENGTHS_FROM_FILTER),
    "tkf+de_raw": (_M.METHOD_TKF_PLUS_DE, _B.BONE_LENGTHS_FROM_RAW),
    "tkf+de_tkf": (_M.METHOD_TKF_PLUS_DE, _B.BONE_LENGTHS_FROM_FILTER),
    "tkf+de_ref": (_M.METHOD_TKF_PLUS_DE, _B.BONE_LENGTHS_GIVEN),
    "tkf_u-de_tkf": (_M.METHOD_TKF_U_DE, _B.BONE_LENGTHS_FROM_FILTER),
    "tkf_u-de_ref": (_M.METHOD_TKF_U_DE, _B.BONE_LENGTHS_GIVEN),
    "tkf_g-de_tkf": (_M.METHOD_TKF_G_DE, _B.BONE_LENGTHS_FROM_FILTER),
    "tkf_g-de_ref": (_M.METHOD_TKF_G_DE, _B.BONE_LENGTHS_GIVEN),
    "default": (_M.METHOD_DEFAULT, _B.BONE_LENGTHS_FROM_FILTER),
    "one_euro": (_M.METHOD_ONE_EURO, _B.BONE_LENGTHS_FROM_FILTER),
    "kf+projection": (_M.METHOD_KF_PROJECTION, _B.BONE_LENGTHS_FROM_FILTER),
}
# Our methods also take an explicit source: "default_ref", "kf+projection_raw".
for _name in ("default", "kf+projection"):
    for _suffix, _source in (("_raw", _B.BONE_LENGTHS_FROM_RAW),
                             ("_tkf", _B.BONE_LENGTHS_FROM_FILTER),
                             ("_ref", _B.BONE_LENGTHS_GIVEN)):
        _METHODS[_name + _suffix] = (_METHODS[_name][0], _source)
_OFFLINE = ("offline", "rts", "butterworth")


def method_names():
    """Every method name Session accepts ("server" = the server's --default_method)."""
    return sorted(_METHODS) + ["server"]


def method_to_proto(name):
    """(Method, BoneLengthSource) for a CLI method name; ValueError naming the known ones."""
    if name == "server":
        return _M.METHOD_UNSPECIFIED, _B.BONE_LENGTHS_UNSPECIFIED
    if name in _METHODS:
        return _METHODS[name]
    if name in _OFFLINE:
        raise ValueError("method %r is a whole-recording method, not a streaming one: "
                         "use `mocap-refine refine --method %s`" % (name, name))
    raise ValueError("unknown method %r; known: %s" % (name, ", ".join(method_names())))


Bone = collections.namedtuple("Bone", "name parent child")


class SkeletonDescription(collections.namedtuple(
        "SkeletonDescription", "name joint_names parents bones angle_names")):
    """A skeleton as the server describes it: joint j is row j of positions_m."""

    @classmethod
    def from_proto(cls, message):
        return cls(message.name, list(message.joint_names), list(message.parents),
                   [Bone(b.name, b.parent, b.child) for b in message.bones],
                   list(message.angle_names))


class Opened(collections.namedtuple(
        "Opened", "session_id skeleton method_name nominal_rate_hz lag_ms seed "
                  "checkpoint_interval_frames inbox_capacity sensor")):
    """What the server resolved at the open (SessionOpened)."""

    @classmethod
    def from_proto(cls, message):
        return cls(message.session_id, SkeletonDescription.from_proto(message.skeleton),
                   message.method_name, message.nominal_rate_hz, message.lag_ms, message.seed,
                   message.checkpoint_interval_frames, message.inbox_capacity, message.sensor)


class Summary(collections.namedtuple(
        "Summary", "frames_received frames_refined duplicates_ignored "
                   "frames_with_input_problems missing_joint_frames checkpoints_sent")):
    """The server's last message of a closed session (SessionSummary)."""

    @classmethod
    def from_proto(cls, message):
        return cls(message.frames_received, message.frames_refined,
                   message.duplicates_ignored, message.frames_with_input_problems,
                   message.missing_joint_frames, message.checkpoints_sent)


class RefinedFrame(collections.namedtuple(
        "RefinedFrame", "sequence capture_time_us positions_m position_sigma_m bone_lengths_m "
                        "angles_deg queue_us processing_us joint_observed")):
    """One refined frame: positions_m J x 3 metres, position_sigma_m per joint,
    bone_lengths_m per bone, angles_deg per angle (NaN = undefined), in the orders
    of Session.opened.skeleton; queue_us and processing_us the server's timing;
    joint_observed per joint, whether the sensor measured it in this frame (an
    unobserved joint is predicted, or placed from the skeleton with a large sigma)."""


def frame_from_proto(message, as_numpy):
    values = list(message.positions_m)
    if as_numpy:
        positions = numpy.asarray(values, dtype=numpy.float64).reshape(-1, 3)
        sigma = numpy.asarray(message.position_sigma_m, dtype=numpy.float64)
        bones = numpy.asarray(message.bone_lengths_m, dtype=numpy.float64)
        angles = numpy.asarray(message.angles_deg, dtype=numpy.float64)
        observed = numpy.asarray(message.joint_observed, dtype=bool)
    else:
        positions = [values[i:i + 3] for i in range(0, len(values), 3)]
        sigma = list(message.position_sigma_m)
        bones = list(message.bone_lengths_m)
        angles = [a if not math.isnan(a) else math.nan for a in message.angles_deg]
        observed = list(message.joint_observed)
    return RefinedFrame(message.sequence, message.capture_time_us, positions, sigma, bones,
                        angles, message.timing.queue_us, message.timing.processing_us, observed)
