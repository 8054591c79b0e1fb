"""mocap_refine.Session and describe_skeletons against real mocap-refine-server processes."""
import math
import threading
import time

import grpc
import numpy
import pytest

import mocap_refine
from mocap_refine._proto import refiner_pb2

# lower6 (core/skeleton/builtin.cc): LeftHip, LeftKnee, LeftAnkle, RightHip,
# RightKnee, RightAnkle.
LOWER6 = ["LeftHip", "LeftKnee", "LeftAnkle", "RightHip", "RightKnee", "RightAnkle"]


def pose(k):
    """A standing person whose knees swing forward by up to 5 cm (frame k of 30 Hz)."""
    swing = 0.05 * math.sin(2 * math.pi * k / 30.0)
    return [[-0.1, 0.9, 0.0], [-0.1, 0.5, swing], [-0.1, 0.1, 0.0],
            [0.1, 0.9, 0.0], [0.1, 0.5, -swing], [0.1, 0.1, 0.0]]


def as_float32(values):
    return numpy.asarray(values, dtype=numpy.float32).astype(numpy.float64)


def test_describe_skeletons_lists_the_built_ins_and_methods_session_accepts(server):
    description = mocap_refine.describe_skeletons(server.address)
    names = [s.name for s in description.skeletons]
    assert names[:2] == ["cmu21", "lower6"]
    lower6 = mocap_refine.describe_skeletons(server.address, "lower6").skeletons
    assert [s.name for s in lower6] == ["lower6"]
    assert lower6[0].joint_names == LOWER6
    assert lower6[0].parents == [-1, 0, 1, 0, 3, 4]  # the Build() order above
    # Every method the server names is one Session can open.
    for method in description.method_names:
        mocap_refine.method_to_proto(method)
    assert "default" in description.method_names


def test_raw_passes_lists_through_and_returns_numpy_arrays(server):
    # Method raw passes the input through (refiner.proto, METHOD_RAW): the
    # refined positions are the sent ones as float32.
    with mocap_refine.Session(server.address, skeleton="lower6", method="raw", rate_hz=30,
                              numpy=True) as session:
        assert session.joint_names == LOWER6
        assert session.opened.method_name == "raw"
        for k in range(60):
            assert session.send(pose(k), capture_time_us=k * 33_333) == k + 1
        summary = session.close()
        frames = list(session)
    assert summary.frames_received == 60 and summary.frames_refined == 60
    assert [f.sequence for f in frames] == list(range(1, 61))
    assert [f.capture_time_us for f in frames] == [k * 33_333 for k in range(60)]
    for k, frame in enumerate(frames):
        assert isinstance(frame.positions_m, numpy.ndarray)
        assert frame.positions_m.shape == (6, 3)
        numpy.testing.assert_array_equal(frame.positions_m, as_float32(pose(k)))
        assert len(frame.bone_lengths_m) == 5  # 6 joints, one root
        assert len(frame.angles_deg) == len(session.angle_names)


def test_numpy_input_and_list_output_give_the_same_results_as_lists(server):
    def run(make_input, as_numpy):
        with mocap_refine.Session(server.address, skeleton="lower6", method="tkf", rate_hz=30,
                                  numpy=as_numpy) as session:
            for k in range(30):
                session.send(make_input(k), confidences=[1.0] * 6, capture_time_us=k * 33_333)
            session.close()
            return list(session)

    from_lists = run(pose, False)
    from_arrays = run(lambda k: numpy.asarray(pose(k)).reshape(-1), True)
    assert len(from_lists) == len(from_arrays) == 30
    for a, b in zip(from_lists, from_arrays):
        assert isinstance(a.positions_m, list) and len(a.positions_m) == 6
        numpy.testing.assert_array_equal(numpy.asarray(a.positions_m), b.positions_m)


def test_wrong_skeleton_raises_the_servers_status_and_message(server):
    with pytest.raises(mocap_refine.RefinerError) as raised:
        mocap_refine.Session(server.address, skeleton="lower7")
    assert raised.value.code == grpc.StatusCode.INVALID_ARGUMENT
    assert "lower7" in raised.value.details
    assert raised.value.server == server.address
    assert str(raised.value).startswith("INVALID_ARGUMENT: ")


def test_wrong_number_of_positions_raises_the_servers_status(server):
    session = mocap_refine.Session(server.address, skeleton="lower6", method="raw")
    session.send(pose(0), capture_time_us=0)
    session.send(pose(1)[:5], capture_time_us=33_333)  # 5 joints for a 6-joint skeleton
    with pytest.raises(mocap_refine.RefinerError) as raised:
        session.close()
    assert raised.value.code == grpc.StatusCode.INVALID_ARGUMENT
    assert "15" in raised.value.details and "18" in raised.value.details  # 5·3 values of 6·3
    # Not retried: the frame would be refused again.
    assert session.reconnects == 0
    with pytest.raises(mocap_refine.RefinerError):
        session.send(pose(2), capture_time_us=66_666)


def test_unreachable_server_fails_within_connect_timeout_with_one_clear_message():
    with pytest.raises(mocap_refine.RefinerError) as raised:
        mocap_refine.Session("127.0.0.1:1", skeleton="lower6", connect_timeout_s=0.5)
    assert raised.value.code == grpc.StatusCode.UNAVAILABLE
    assert raised.value.details.startswith(
        "cannot connect to mocap-refine-server at 127.0.0.1:1 within 0.5 s (plaintext): check")


def test_whole_recording_methods_point_at_refine():
    for method in ("offline", "rts", "butterworth"):
        with pytest.raises(ValueError, match="mocap-refine refine --method " + method):
            mocap_refine.Session("127.0.0.1:1", skeleton="lower6", method=method)
    with pytest.raises(ValueError, match="unknown method 'tkff'"):
        mocap_refine.Session("127.0.0.1:1", skeleton="lower6", method="tkff")


def test_the_sensor_profile_is_sent_and_an_unknown_one_refused(server):
    session = mocap_refine.Session(server.address, skeleton="lower6", sensor="kinect_v2")
    session.send(pose(0), capture_time_us=0)
    assert session.opened.sensor == "kinect_v2"
    session.close()
    with pytest.raises(mocap_refine.RefinerError) as error:
        bad = mocap_refine.Session(server.address, skeleton="lower6", sensor="kinect_v9")
        bad.send(pose(0), capture_time_us=0)
        bad.close()
    assert error.value.code == grpc.StatusCode.INVALID_ARGUMENT
    assert "unknown sensor profile 'kinect_v9'" in error.value.details


def test_every_result_says_which_joints_were_measured(server):
    session = mocap_refine.Session(server.address, skeleton="lower6", method="default")
    confidences = [1, 1, 0, 1, 1, 1]  # LeftAnkle lost from the start
    for k in range(5):
        session.send(pose(k), confidences=confidences, capture_time_us=k * 33_333)
    session.close()
    results = list(session)
    assert len(results) == 5
    for frame in results:
        assert frame.joint_observed == [True, True, False, True, True, True]
        assert all(math.isfinite(c) for xyz in frame.positions_m for c in xyz)


def stream(session, frames, results, first, last):
    for k in range(first, last):
        session.send(pose(k), capture_time_us=k * 33_333)
        results.extend(session.poll())


def test_resumes_on_the_next_server_from_the_last_checkpoint_like_the_cpp_client(start_server):
    a, b = start_server(), start_server()
    # What an uninterrupted session returns (every method here is seeded and
    # causal, so a resumed session must return the same frames).
    with mocap_refine.Session(b.address, skeleton="lower6", method="tkf", rate_hz=30,
                              checkpoint_interval_frames=10) as reference:
        for k in range(60):
            reference.send(pose(k), capture_time_us=k * 33_333)
        reference.close()
        expected = list(reference)

    session = mocap_refine.Session([a.address, b.address], skeleton="lower6", method="tkf",
                                   rate_hz=30, checkpoint_interval_frames=10, jitter_seed=3)
    results = []
    stream(session, 60, results, 0, 30)
    # Wait (bounded) until a has refined 25 frames, so checkpoints of frames
    # 10 and 20 came, then lose a without a drain.
    for _ in range(200):
        if len(results) >= 25:
            break
        results.extend(session.poll())
        time.sleep(0.05)
    assert len(results) >= 25
    a.kill()
    stream(session, 60, results, 30, 60)
    session.close()
    results.extend(session)
    assert session.reconnects == 1
    assert session.server == b.address
    assert [f.sequence for f in results] == list(range(1, 61))  # each once, in order
    for got, want in zip(results, expected):
        assert got.positions_m == want.positions_m, got.sequence
        assert got.bone_lengths_m == want.bone_lengths_m, got.sequence


def test_poll_and_receive_from_two_threads(server):
    received = []
    with mocap_refine.Session(server.address, skeleton="lower6", method="kf") as session:
        reader = threading.Thread(target=lambda: received.extend(session))
        reader.start()
        for k in range(45):
            session.send(pose(k), capture_time_us=k * 33_333)
        session.close()
        reader.join(timeout=30)
    assert [f.sequence for f in received] == list(range(1, 46))


def test_on_result_gets_every_frame_in_order_on_the_reader_thread(server):
    received = []
    threads = set()

    def on_result(frame):
        received.append(frame.sequence)
        threads.add(threading.current_thread().name)

    with mocap_refine.Session(server.address, skeleton="lower6", method="kf",
                              on_result=on_result) as session:
        for k in range(30):
            session.send(pose(k), capture_time_us=k * 33_333)
        session.close()
        assert session.poll() == []  # nothing queued: the callback took every frame
    assert received == list(range(1, 31))
    assert threads == {"mocap-refine-session"}


def test_bearer_token_is_sent_and_a_wrong_one_is_the_servers_refusal(start_server, tmp_path):
    tokens = tmp_path / "tokens.txt"
    tokens.write_text("station-secret\n")
    server = start_server("--auth_tokens_file=%s" % tokens)
    with pytest.raises(mocap_refine.RefinerError) as raised:
        mocap_refine.Session(server.address, skeleton="lower6", token="wrong")
    assert raised.value.code == grpc.StatusCode.UNAUTHENTICATED
    with pytest.raises(mocap_refine.RefinerError) as raised:
        mocap_refine.describe_skeletons(server.address)
    assert raised.value.code == grpc.StatusCode.UNAUTHENTICATED
    with mocap_refine.Session(server.address, skeleton="lower6", method="raw",
                              token="station-secret") as session:
        session.send(pose(0), capture_time_us=0)
        assert session.close().frames_refined == 1
    names = [s.name for s in mocap_refine.describe_skeletons(server.address,
                                                             token="station-secret").skeletons]
    assert "lower6" in names
