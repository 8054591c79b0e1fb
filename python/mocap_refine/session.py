"""Session: one capture session streamed to mocap-refine-server, resumed after a break.

    with Session("127.0.0.1:50051", skeleton="lower6", method="default", rate_hz=30.0) as session:
        for k, pose in enumerate(sensor):                       # pose: 6 x 3 metres
            session.send(pose, capture_time_us=k * 33_333)
            for frame in session.poll():                        # the results that arrived
                print(frame.sequence, frame.angles_deg)
        summary = session.close()                               # the last results, then the summary
        rest = list(session)                                    # what poll() had not taken yet

It behaves as the C++ ResumingSession (client/lib/resuming_session.h): every
frame sent after the last Checkpoint the server sent is kept; when the stream
breaks (UNAVAILABLE, ABORTED, UNKNOWN, INTERNAL, CANCELLED by the other side,
or an end without the summary) it reconnects to the same or the next server of
the list with bounded exponential backoff and jitter, opens with that
checkpoint, resends the kept frames, and drops results it has delivered once.
A refusal that is not worth retrying (bad options, wrong skeleton, wrong
number of positions, bad token) is raised as RefinerError with the server's
status code and message, from the constructor, send(), poll(), receive() or
close(), whichever comes first.

One reader thread per session receives the responses; send() never waits for
the server (frames queue in memory). The sessions of a process share one gRPC
channel per server.
"""
import collections
import queue
import random
import threading
import time
import warnings

import grpc

from ._proto import refiner_pb2 as pb
from ._proto import refiner_pb2_grpc as pb_grpc
from .types import (RefinerError, Opened, SkeletonDescription, Summary, frame_from_proto,
                    method_to_proto, split_servers)

try:
    import numpy
except ImportError:  # numpy is optional: lists work without it
    numpy = None

# The codes after which a stream is worth resuming elsewhere (IsRetryable in C++).
RETRYABLE = frozenset({grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.ABORTED,
                       grpc.StatusCode.UNKNOWN, grpc.StatusCode.INTERNAL,
                       grpc.StatusCode.CANCELLED})


def _flatten(values, what):
    """A flat list of floats from a numpy array, a flat list or a list of [x, y, z]."""
    if numpy is not None and isinstance(values, numpy.ndarray):
        return numpy.asarray(values, dtype=numpy.float64).reshape(-1).tolist()
    flat = []
    for value in values:
        if isinstance(value, (list, tuple)) or (numpy is not None and
                                                isinstance(value, numpy.ndarray)):
            flat.extend(float(v) for v in value)
        else:
            flat.append(float(value))
    if not flat:
        raise ValueError("%s: empty" % what)
    return flat


def channel_for(server, token=None, tls_ca=None, tls_cert=None, tls_key=None,
                tls_server_name=None, options=None):
    """A gRPC channel to HOST:PORT, plaintext or TLS; with the bearer token on every call."""
    channel_options = list(options or [])
    if tls_ca is None:
        return grpc.insecure_channel(server, options=channel_options)  # token: _metadata
    with open(tls_ca, "rb") as f:
        ca = f.read()
    cert = key = None
    if tls_cert is not None:
        with open(tls_cert, "rb") as f:
            cert = f.read()
        with open(tls_key, "rb") as f:
            key = f.read()
    credentials = grpc.ssl_channel_credentials(root_certificates=ca, private_key=key,
                                               certificate_chain=cert)
    if token:
        credentials = grpc.composite_channel_credentials(
            credentials, grpc.access_token_call_credentials(token))
    if tls_server_name:
        channel_options.append(("grpc.ssl_target_name_override", tls_server_name))
    return grpc.secure_channel(server, credentials, options=channel_options)


class _ChannelPool:
    """One channel per server and connection options, shared by every Session of the
    process (gRPC multiplexes their streams over one connection; a channel each would
    cost a polling thread each). Closed when the last user releases it."""

    def __init__(self):
        self._lock = threading.Lock()
        self._channels = {}  # key -> [channel, users]

    def acquire(self, server, connection):
        key = (server,) + tuple(sorted(connection.items()))
        with self._lock:
            entry = self._channels.get(key)
            if entry is None:
                entry = self._channels[key] = [channel_for(server, **connection), 0]
            entry[1] += 1
            return key, entry[0]

    def release(self, key):
        with self._lock:
            entry = self._channels[key]
            entry[1] -= 1
            if entry[1] == 0:
                del self._channels[key]
                entry[0].close()


_CHANNELS = _ChannelPool()


def _metadata(token, tls_ca):
    # On TLS the token travels as call credentials (channel_for); plaintext
    # servers still read it from the metadata.
    if token and tls_ca is None:
        return (("authorization", "Bearer " + token),)
    return ()


def _wait_ready(channel, server, timeout_s, tls):
    try:
        grpc.channel_ready_future(channel).result(timeout=timeout_s)
    except grpc.FutureTimeoutError:
        raise RefinerError(
            grpc.StatusCode.UNAVAILABLE,
            "cannot connect to mocap-refine-server at %s within %g s (%s)"
            % (server, timeout_s, "TLS" if tls else "plaintext"), server) from None


def describe_skeletons(server="127.0.0.1:50051", name="", token=None, timeout_s=10.0,
                       tls_ca=None, tls_cert=None, tls_key=None, tls_server_name=None):
    """The server's built-in skeletons (one by name, or all) and its method names.

    Returns a Description with .skeletons (SkeletonDescription: name, joint_names,
    parents, bones, angle_names), .method_names and .default_method.
    """
    channel = channel_for(server, token, tls_ca, tls_cert, tls_key, tls_server_name)
    try:
        _wait_ready(channel, server, timeout_s, tls_ca is not None)
        stub = pb_grpc.RefinerStub(channel)
        try:
            response = stub.DescribeSkeletons(pb.DescribeSkeletonsRequest(name=name),
                                              timeout=timeout_s,
                                              metadata=_metadata(token, tls_ca))
        except grpc.RpcError as error:
            raise RefinerError(error.code(), error.details(), server) from None
    finally:
        channel.close()
    return Description(
        skeletons=[SkeletonDescription.from_proto(s) for s in response.skeletons],
        method_names=list(response.method_names),
        default_method=pb.Method.Name(response.default_method))


Description = collections.namedtuple("Description", "skeletons method_names default_method")


class Session:
    """One capture session; see the module's documentation.

    servers: "HOST:PORT", "a:1,b:2" or a list; the first is tried first.
    skeleton: a built-in skeleton name ("lower6", "cmu21", "kinect_v2", "azure_kinect").
    method: a method name as the CLI writes it ("default", "tkf", "tkf+de_raw", ...).
    rate_hz: the sensor's nominal frame rate.
    sensor: the sensor profile name, sent as SessionOpen.sensor where the API has it.
    numpy: refined frames carry numpy arrays (positions J x 3) instead of lists.
    on_result: called with each RefinedFrame on the session's reader thread, in
        order, instead of queueing it for poll()/receive(); it should return quickly
        (while it runs no further response is read).
    connect_timeout_s: the first open gives up after this long over every server
        (each attempt waits at most attempt_timeout_s); later resumes are bounded
        by max_attempts per break.
    """

    def __init__(self, servers="127.0.0.1:50051", skeleton="cmu21", method="default",
                 rate_hz=30.0, sensor=None, *, seed=1, lag_ms=0, reference_bone_lengths_m=None,
                 checkpoint_interval_frames=0, token=None, tls_ca=None, tls_cert=None,
                 tls_key=None, tls_server_name=None, numpy=False, on_result=None,
                 connect_timeout_s=10.0,
                 attempt_timeout_s=2.0, max_attempts=20, initial_backoff_s=0.05,
                 max_backoff_s=2.0, jitter=0.5, jitter_seed=1):
        self._servers = split_servers(servers)
        if not self._servers:
            raise ValueError("servers: at least one HOST:PORT is needed")
        if max_attempts < 1:
            raise ValueError("max_attempts must be >= 1")
        if not 0 < initial_backoff_s <= max_backoff_s:
            raise ValueError("backoff: need 0 < initial_backoff_s <= max_backoff_s")
        if not 0.0 <= jitter <= 1.0:
            raise ValueError("jitter must be in [0, 1]")
        if not connect_timeout_s > 0 or not attempt_timeout_s > 0:
            raise ValueError("connect_timeout_s and attempt_timeout_s must be > 0")
        if numpy and globals()["numpy"] is None:
            raise ValueError("numpy=True needs numpy (Debian: python3-numpy)")
        method_value, bone_lengths = method_to_proto(method)
        self._open = pb.SessionOpen(
            skeleton=skeleton, method=method_value, bone_lengths=bone_lengths,
            nominal_rate_hz=float(rate_hz), seed=int(seed), lag_ms=int(lag_ms),
            checkpoint_interval_frames=int(checkpoint_interval_frames))
        if reference_bone_lengths_m is not None:
            self._open.reference_bone_lengths_m.extend(
                _flatten(reference_bone_lengths_m, "reference_bone_lengths_m"))
        if sensor is not None:
            if "sensor" in pb.SessionOpen.DESCRIPTOR.fields_by_name:
                self._open.sensor = sensor
            else:
                warnings.warn("sensor=%r not sent: this API's SessionOpen has no sensor field"
                              % (sensor,), stacklevel=2)
        self._connection = dict(token=token, tls_ca=tls_ca, tls_cert=tls_cert, tls_key=tls_key,
                                tls_server_name=tls_server_name)
        self._numpy = bool(numpy)
        self._on_result_callback = on_result
        self._connect_timeout_s = float(connect_timeout_s)
        self._attempt_timeout_s = float(attempt_timeout_s)
        self._max_attempts = int(max_attempts)
        self._initial_backoff_s = float(initial_backoff_s)
        self._max_backoff_s = float(max_backoff_s)
        self._jitter = float(jitter)
        self._random = random.Random(jitter_seed)

        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)
        self._kept = collections.deque()    # v1.Frame sent after the last checkpoint
        self._checkpoint = b""              # Checkpoint.state; empty = none yet
        self._checkpoint_sequence = 0
        self._delivered = 0                 # highest result sequence delivered + 1; 0 = none
        self._results = collections.deque()
        self._requests = None               # the current stream's request queue
        self._call = None                   # the current stream
        self._summary = None
        self._error = None
        self._finished = False              # summary seen and the stream ended OK
        self._closing = False
        self._cancelled = False
        self._opened = None
        self._server = None
        self._reconnects = 0
        self._next_sequence = 1
        self._start = time.monotonic()
        self._reader = threading.Thread(target=self._run, name="mocap-refine-session",
                                        daemon=True)
        self._reader.start()
        with self._changed:
            while self._opened is None and self._error is None:
                self._changed.wait()
            if self._opened is None:
                error = self._error
        if self._opened is None:
            self._reader.join()
            raise error

    # What the server said at the open.
    @property
    def opened(self):
        """Opened: session_id, skeleton (joint, bone and angle names), method_name, ..."""
        return self._opened

    @property
    def joint_names(self):
        return self._opened.skeleton.joint_names

    @property
    def angle_names(self):
        return self._opened.skeleton.angle_names

    @property
    def reconnects(self):
        """Streams resumed after a break so far."""
        with self._lock:
            return self._reconnects

    @property
    def server(self):
        """The server of the current stream."""
        with self._lock:
            return self._server

    @property
    def kept_frames(self):
        """Frames kept for a resend (sent after the last checkpoint)."""
        with self._lock:
            return len(self._kept)

    def send(self, positions, confidences=None, capture_time_us=None, sequence=None):
        """Sends one frame; returns its sequence (1, 2, ... unless given).

        positions: J x 3 metres (numpy array, list of [x, y, z]) or the 3J values
        flat; confidences: J values in [0, 1] (None: all 1); capture_time_us:
        the sensor's clock, microseconds, increasing (None: this process's
        monotonic clock since the session opened).
        """
        frame = pb.Frame()
        frame.positions_m.extend(_flatten(positions, "positions"))
        if confidences is not None:
            frame.confidence.extend(_flatten(confidences, "confidences"))
        if capture_time_us is None:
            capture_time_us = int((time.monotonic() - self._start) * 1e6)
        frame.capture_time_us = int(capture_time_us)
        with self._lock:
            if self._error is not None:
                raise self._error
            if self._closing:
                raise RuntimeError("send after close()")
            if sequence is None:
                sequence = self._next_sequence
            frame.sequence = int(sequence)
            self._next_sequence = frame.sequence + 1
            self._kept.append(frame)
            if self._requests is not None:
                self._requests.put(pb.RefineRequest(frame=frame))
        return frame.sequence

    def poll(self):
        """The refined frames that arrived and were not taken yet (never waits)."""
        with self._lock:
            taken = list(self._results)
            self._results.clear()
            if not taken and self._error is not None:
                raise self._error
            return taken

    def receive(self, timeout=None):
        """The next refined frame, waiting for it; None once the session ended and
        every frame was taken, or after `timeout` seconds."""
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._changed:
            while not self._results:
                if self._error is not None:
                    raise self._error
                if self._finished:
                    return None
                remaining = None if deadline is None else deadline - time.monotonic()
                if remaining is not None and remaining <= 0:
                    return None
                self._changed.wait(remaining)
            return self._results.popleft()

    def __iter__(self):
        """The refined frames in order until the session ended (after close())."""
        while True:
            frame = self.receive()
            if frame is None:
                return
            yield frame

    def close(self, timeout=None):
        """Half-closes, waits for the last results and the summary (resuming when the
        stream breaks first) and returns the Summary. Idempotent."""
        with self._changed:
            if not self._closing:
                self._closing = True
                if self._requests is not None:
                    self._requests.put(None)
            deadline = None if timeout is None else time.monotonic() + timeout
            while not self._finished and self._error is None:
                remaining = None if deadline is None else deadline - time.monotonic()
                if remaining is not None and remaining <= 0:
                    raise TimeoutError("the session did not close within %g s" % timeout)
                self._changed.wait(remaining)
            if self._error is not None:
                raise self._error
            return self._summary

    def cancel(self):
        """Ends the stream now (the server sees a cancellation); no resume."""
        with self._lock:
            self._cancelled = True
            self._closing = True
            call = self._call
            if self._requests is not None:
                self._requests.put(None)
        if call is not None:
            call.cancel()
        self._reader.join()

    def __enter__(self):
        return self

    def __exit__(self, kind, value, traceback):
        if kind is None:
            self.close()
        else:
            self.cancel()
        return False

    # The reader thread.
    def _run(self):
        first_open = True
        deadline = time.monotonic() + self._connect_timeout_s
        ever_connected = False
        attempt = 0
        backoff_s = self._initial_backoff_s
        index = 0
        advance = False
        last = None
        while True:
            if attempt > 0:
                wait_s = backoff_s * (1.0 - self._jitter * self._random.random())
                if first_open:
                    wait_s = min(wait_s, max(0.0, deadline - time.monotonic()))
                time.sleep(wait_s)
                backoff_s = min(self._max_backoff_s, 2.0 * backoff_s)
            timeout_s = self._attempt_timeout_s
            if first_open:
                remaining = deadline - time.monotonic()
                if remaining < 1e-3:
                    break
                timeout_s = min(timeout_s, remaining)
            if advance or attempt > 0:
                index = (index + 1) % len(self._servers)
            server = self._servers[index]
            opened, connected, error = self._stream(server, timeout_s)
            ever_connected = ever_connected or connected
            with self._lock:
                if self._finished or self._cancelled:
                    self._changed.notify_all()
                    return
            if error is not None and error.code not in RETRYABLE:
                self._fail(error)
                return
            last = error
            if opened:
                # A new break: a fresh round of attempts from the next server.
                first_open = False
                attempt = 0
                backoff_s = self._initial_backoff_s
                advance = True
                continue
            attempt += 1
            if attempt >= self._max_attempts:
                break
        if first_open and not ever_connected:
            tls = self._connection["tls_ca"] is not None
            self._fail(RefinerError(
                grpc.StatusCode.UNAVAILABLE,
                "cannot connect to mocap-refine-server at %s within %g s (%s): check that the "
                "server is running there and listening on that port, and %s"
                % (", ".join(self._servers), self._connect_timeout_s,
                   "TLS" if tls else "plaintext",
                   "the CA and tls_server_name" if tls else "whether it expects TLS"),
                ", ".join(self._servers)))
            return
        message = "gave up after %d attempts to (re)open the session" % self._max_attempts
        if last is not None:
            message += ": " + last.details
        self._fail(RefinerError(last.code if last is not None else grpc.StatusCode.UNAVAILABLE,
                                message, self._servers[index]))

    def _fail(self, error):
        with self._changed:
            self._error = error
            self._changed.notify_all()

    def _stream(self, server, timeout_s):
        """One stream on `server`, read to its end: (opened, connected, RefinerError or None).

        None as the error with opened: the stream ended cleanly; without the summary
        that is a break too (UNAVAILABLE)."""
        key, channel = _CHANNELS.acquire(server, self._connection)
        requests = queue.Queue()
        try:
            try:
                _wait_ready(channel, server, timeout_s, self._connection["tls_ca"] is not None)
            except RefinerError as error:
                return False, False, error
            stub = pb_grpc.RefinerStub(channel)
            with self._lock:
                open_message = pb.SessionOpen()
                open_message.CopyFrom(self._open)
                open_message.resume_checkpoint = self._checkpoint
                requests.put(pb.RefineRequest(open=open_message))
                for frame in self._kept:
                    requests.put(pb.RefineRequest(frame=frame))
                if self._closing:
                    requests.put(None)
                self._requests = requests
                self._server = server
            call = stub.Refine(iter(requests.get, None),
                               metadata=_metadata(self._connection["token"],
                                                  self._connection["tls_ca"]))
            with self._lock:
                self._call = call
                if self._cancelled:
                    call.cancel()
            opened = False
            summary_seen = False
            try:
                for response in call:
                    kind = response.WhichOneof("kind")
                    if kind == "opened":
                        with self._changed:
                            if self._opened is None:
                                self._opened = Opened.from_proto(response.opened)
                            elif not opened:
                                self._reconnects += 1
                            self._changed.notify_all()
                        opened = True
                    elif kind == "result":
                        self._on_result(response.result)
                    elif kind == "checkpoint":
                        self._on_checkpoint(response.checkpoint)
                    elif kind == "summary":
                        summary_seen = True
                        with self._lock:
                            self._summary = Summary.from_proto(response.summary)
            except grpc.RpcError as error:
                return opened, True, RefinerError(error.code(), error.details(), server)
            if summary_seen:
                with self._changed:
                    self._finished = True
                    self._changed.notify_all()
                return opened, True, None
            return opened, True, RefinerError(
                grpc.StatusCode.UNAVAILABLE, "the stream ended before the session's summary",
                server)
        finally:
            with self._lock:
                if self._requests is requests:
                    self._requests = None
                self._call = None
            requests.put(None)  # frees gRPC's request-reading thread
            _CHANNELS.release(key)

    def _on_result(self, result):
        with self._changed:
            if self._delivered > 0 and result.sequence < self._delivered:
                return  # delivered once already (re-sent by the resumed session)
            self._delivered = result.sequence + 1
            if self._on_result_callback is None:
                self._results.append(frame_from_proto(result, self._numpy))
                self._changed.notify_all()
                return
        self._on_result_callback(frame_from_proto(result, self._numpy))

    def _on_checkpoint(self, checkpoint):
        with self._lock:
            self._checkpoint = checkpoint.state
            self._checkpoint_sequence = checkpoint.last_sequence
            while self._kept and self._kept[0].sequence <= self._checkpoint_sequence:
                self._kept.popleft()
