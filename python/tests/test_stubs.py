"""The committed gRPC stubs are what python/generate_stubs.py makes of proto/ today."""
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
PYTHON = os.path.dirname(HERE)
sys.path.insert(0, PYTHON)

import generate_stubs  # noqa: E402  (python/generate_stubs.py)


def test_committed_stubs_match_the_proto(tmp_path):
    generate_stubs.generate(str(tmp_path))
    committed = os.path.join(PYTHON, "mocap_refine", "_proto")
    for name in ("refiner_pb2.py", "refiner_pb2_grpc.py"):
        with open(os.path.join(committed, name), "rb") as f:
            want = f.read()
        with open(os.path.join(str(tmp_path), name), "rb") as f:
            got = f.read()
        assert got == want, ("python/mocap_refine/_proto/%s differs from proto/: run "
                             "python3 python/generate_stubs.py" % name)
