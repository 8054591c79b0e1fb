"""Fixtures: real mocap-refine-server processes on 127.0.0.1, free ports.

MOCAP_SERVER_BINARY and MOCAP_CLI_BINARY name the binaries (ctest sets them;
the default is build/bin/ of the checkout)."""
import os
import re
import signal
import subprocess
import sys
import time

import pytest

CHECKOUT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(CHECKOUT, "python"))


def binary(variable, name):
    path = os.environ.get(variable, os.path.join(CHECKOUT, "build", "bin", name))
    if not os.access(path, os.X_OK):
        pytest.fail("%s: %s is not an executable (build first, or set %s)" % (name, path, variable))
    return path


class ServerProcess:
    """mocap-refine-server --listen=127.0.0.1:0; .address once it logged server_started."""

    def __init__(self, log_path, *flags):
        self.log_path = log_path
        self._log = open(log_path, "wb")
        self.process = subprocess.Popen(
            [binary("MOCAP_SERVER_BINARY", "mocap-refine-server"), "--listen=127.0.0.1:0",
             "--workers=1"] + list(flags), stdout=subprocess.DEVNULL, stderr=self._log)
        port = None
        for _ in range(200):  # 20 s at most
            with open(log_path, "rb") as f:
                found = re.search(rb'"port":(\d+)', f.read())
            if found:
                port = int(found.group(1))
                break
            if self.process.poll() is not None:
                break
            time.sleep(0.1)
        if port is None:
            self.stop()
            with open(log_path, "rb") as f:
                pytest.fail("the server did not start: %s" % f.read().decode(errors="replace"))
        self.address = "127.0.0.1:%d" % port

    def kill(self):
        """SIGKILL: the server is lost without a drain."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGKILL)
        self.process.wait(timeout=20)

    def stop(self):
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=20)
        self._log.close()


@pytest.fixture
def start_server(tmp_path):
    """start_server(*flags) -> ServerProcess; every one is stopped after the test."""
    started = []

    def start(*flags):
        server = ServerProcess(str(tmp_path / ("server%d.log" % len(started))), *flags)
        started.append(server)
        return server

    yield start
    for server in started:
        server.stop()


@pytest.fixture
def server(start_server):
    return start_server()
