#!/usr/bin/env python3
"""Regenerates the gRPC stubs of mocap_refine from proto/ with Debian's grpc_tools.

    python3 python/generate_stubs.py                 # rewrites python/mocap_refine/_proto/
    python3 python/generate_stubs.py --out DIR       # writes DIR/refiner_pb2.py, DIR/refiner_pb2_grpc.py

The stubs are committed so that PYTHONPATH=python works without a build; the
test python/tests/test_stubs.py regenerates them into a scratch directory and
fails when they differ from the committed ones. The one change made to
grpc_tools' output: the service module imports the messages relatively
(from . import refiner_pb2), so the stubs live inside the package.
"""
import argparse
import os
import shutil
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
PROTO_ROOT = os.path.join(os.path.dirname(HERE), "proto")
PROTO = "mocap/refine/v1/refiner.proto"
ABSOLUTE_IMPORT = "from mocap.refine.v1 import refiner_pb2 as"
RELATIVE_IMPORT = "from . import refiner_pb2 as"


def generate(out_dir, proto_root=PROTO_ROOT):
    """Writes refiner_pb2.py and refiner_pb2_grpc.py into out_dir."""
    from grpc_tools import protoc  # Debian: python3-grpc-tools

    with tempfile.TemporaryDirectory() as scratch:
        code = protoc.main(["grpc_tools.protoc", "-I" + proto_root, "--python_out=" + scratch,
                            "--grpc_python_out=" + scratch, os.path.join(proto_root, PROTO)])
        if code != 0:
            raise RuntimeError("grpc_tools.protoc failed with exit code %d on %s" % (code, PROTO))
        generated = os.path.join(scratch, os.path.dirname(PROTO))
        os.makedirs(out_dir, exist_ok=True)
        shutil.copyfile(os.path.join(generated, "refiner_pb2.py"),
                        os.path.join(out_dir, "refiner_pb2.py"))
        with open(os.path.join(generated, "refiner_pb2_grpc.py"), encoding="utf-8") as f:
            service = f.read()
        if ABSOLUTE_IMPORT not in service:
            raise RuntimeError("refiner_pb2_grpc.py: the import of refiner_pb2 was not found")
        with open(os.path.join(out_dir, "refiner_pb2_grpc.py"), "w", encoding="utf-8") as f:
            f.write(service.replace(ABSOLUTE_IMPORT, RELATIVE_IMPORT))


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=os.path.join(HERE, "mocap_refine", "_proto"))
    parser.add_argument("--proto_root", default=PROTO_ROOT)
    args = parser.parse_args(argv)
    generate(args.out, args.proto_root)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
