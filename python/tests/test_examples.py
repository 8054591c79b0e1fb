"""The examples a station developer copies: python/examples/replay_csv.py and the
stations of docs/examples, which docs/service.md shows byte for byte."""
import os
import re
import subprocess
import sys

from conftest import CHECKOUT, binary


def run_python(args, **kwargs):
    environment = dict(os.environ, PYTHONPATH=os.path.join(CHECKOUT, "python"))
    return subprocess.run([sys.executable] + args, env=environment, capture_output=True,
                          text=True, timeout=120, **kwargs)


def test_replay_csv_streams_a_recording_and_writes_the_refined_csv(server, tmp_path):
    walk = str(tmp_path / "walk.csv")
    # 1 s of the synthetic walk (cmu21, 21 joints) at 30 Hz, from the CLI.
    subprocess.run([binary("MOCAP_CLI_BINARY", "mocap-refine"), "convert", "--input",
                    "synthetic:1", "--rate", "30", "--output", walk], check=True, timeout=120)
    refined = str(tmp_path / "refined.csv")
    done = run_python([os.path.join(CHECKOUT, "python", "examples", "replay_csv.py"), walk,
                       "--server", server.address, "--method", "tkf", "--as_fast_as_possible",
                       "--output", refined])
    assert done.returncode == 0, done.stderr
    assert "replayed 30 frames" in done.stdout and "(cmu21)" in done.stdout
    assert "30 refined" in done.stdout
    with open(refined) as f:
        lines = f.read().splitlines()
    assert len(lines) == 31  # header + 30 frames
    assert lines[0].startswith("time_s,Hips_x,Hips_y,Hips_z,")
    assert len(lines[1].split(",")) == 1 + 21 * 3
    # The wrong skeleton named: a message, exit 2.
    wrong = run_python([os.path.join(CHECKOUT, "python", "examples", "replay_csv.py"), walk,
                        "--server", server.address, "--skeleton", "lower6"])
    assert wrong.returncode == 2
    assert "matches no built-in skeleton" in wrong.stderr or "has no columns" in wrong.stderr


def test_python_station_of_the_docs_resumes_when_its_server_is_lost(start_server):
    a, b = start_server(), start_server()
    station = subprocess.Popen(
        [sys.executable, os.path.join(CHECKOUT, "docs", "examples", "station.py"),
         "%s,%s" % (a.address, b.address), "3"],
        env=dict(os.environ, PYTHONPATH=os.path.join(CHECKOUT, "python")),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # The first line comes after 30 results; then server a dies without a drain.
    first = station.stdout.readline()
    assert first.startswith("frame 30,"), first + station.stderr.read()
    a.kill()
    rest, errors = station.communicate(timeout=120)
    assert station.returncode == 0, errors
    # 3 s at 30 Hz = 90 frames, every one refined once, on b after one resume.
    assert rest.splitlines()[-1] == (
        "station: 90 frames sent, 90 refined, resumed 1 time(s), finished on %s" % b.address)


def fenced_blocks(markdown, language):
    return re.findall(r"^```%s\n(.*?)^```$" % language, markdown, re.S | re.M)


def test_service_md_shows_the_tested_stations_byte_for_byte():
    with open(os.path.join(CHECKOUT, "docs", "service.md"), encoding="utf-8") as f:
        markdown = f.read()
    for name, language in (("station.cc", "cpp"), ("station.py", "python"),
                           ("CMakeLists.txt", "cmake")):
        with open(os.path.join(CHECKOUT, "docs", "examples", name), encoding="utf-8") as f:
            source = f.read()
        assert source in fenced_blocks(markdown, language), (
            "docs/service.md has no ```%s block equal to docs/examples/%s" % (language, name))
