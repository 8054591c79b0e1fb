#!/usr/bin/env python3
"""Scale-out through a real L7 proxy: three mocap-refine-server replicas behind HAProxy
(deploy/haproxy/haproxy.cfg, used as it is), `mocap-refine loadtest --server <proxy>`, and one
replica SIGKILLed mid-run. Every session must end OK, no frame may be lost, and every session
that was on the killed replica must have resumed (from its checkpoint, through the proxy, on a
survivor). Prints the survivors' load (sessions, CPU) and the run's latency percentiles.

  proxy_failover_test.py --server_binary build/bin/mocap-refine-server \
      --cli_binary build/bin/mocap-refine --config deploy/haproxy/haproxy.cfg \
      [--sessions 40 --ramp_s 2 --duration_s 16 --kill_after_s 8] [--report out.json]

Exit codes: 0 pass, 1 a property failed or a process misbehaved, 77 haproxy is not installed
(ctest's SKIP_RETURN_CODE). Every process it starts is SIGKILLed on every exit path, every wait
is bounded.
"""
import argparse
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

SKIP = 77


def log(message):
    print(f"proxy_failover: {message}", flush=True)


class Processes:
    """Children started here; all SIGKILLed and reaped by kill_all()."""

    def __init__(self):
        self.children = []

    def start(self, name, argv, log_path, env=None):
        out = open(log_path, "wb")
        child = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, env=env,
                                 stdin=subprocess.DEVNULL)
        out.close()
        child.name = name
        child.log_path = log_path
        self.children.append(child)
        return child

    def kill_all(self):
        for child in self.children:
            if child.poll() is None:
                child.send_signal(signal.SIGKILL)
        for child in self.children:
            try:
                child.wait(timeout=10)
            except subprocess.TimeoutExpired:
                log(f"{child.name} (pid {child.pid}) did not exit after SIGKILL")


def read(path):
    with open(path, "rb") as f:
        return f.read().decode("utf-8", "replace")


def wait_for(predicate, timeout_s, what):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise RuntimeError(f"timed out after {timeout_s} s waiting for {what}")


def free_port():
    # The port is free when this returns; HAProxy binds it a moment later (a race another
    # process could win: then HAProxy fails to bind and the test says so).
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def cpu_seconds(pid):
    """utime + stime of a live process, from /proc/PID/stat (None once it is gone)."""
    try:
        fields = read(f"/proc/{pid}/stat").rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def loadavg():
    return read("/proc/loadavg").split()[:3]


def sessions_opened(replica):
    return read(replica.log_path).count('"event":"session_opened"')


def sessions_finished(replica):
    return read(replica.log_path).count('"event":"session_finished"')


def start_replica(processes, args, name, key_file, work):
    replica = processes.start(
        name,
        [args.server_binary, "--listen=127.0.0.1:0", f"--workers={args.workers}",
         f"--max_sessions={max(256, args.sessions)}", f"--checkpoint_key_file={key_file}",
         # A checkpoint every second at 30 Hz: a resume resends at most ~30 frames.
         "--checkpoint_interval_frames=30"],
        os.path.join(work, f"{name}.log"))

    def port():
        if replica.poll() is not None:
            raise RuntimeError(f"{name} exited with {replica.returncode}: {read(replica.log_path)}")
        match = re.search(r'"event":"server_started".*?"port":(\d+)', read(replica.log_path))
        return int(match.group(1)) if match else None

    replica.port = wait_for(port, 30, f"{name}'s server_started line")
    return replica


def run(args, processes, work):
    key_file = os.path.join(work, "checkpoint.key")
    with open(key_file, "w") as f:  # the replicas' shared HMAC key (>= 32 bytes)
        f.write(os.urandom(32).hex())
    replicas = [start_replica(processes, args, f"replica{i}", key_file, work) for i in (1, 2, 3)]

    proxy_port = free_port()
    env = dict(os.environ, MOCAP_PROXY_LISTEN=f"127.0.0.1:{proxy_port}")
    for i, replica in enumerate(replicas, 1):
        env[f"MOCAP_REPLICA_{i}"] = f"127.0.0.1:{replica.port}"
    proxy = processes.start("haproxy", [args.haproxy, "-db", "-f", args.config],
                            os.path.join(work, "haproxy.log"), env=env)

    def all_up():
        if proxy.poll() is not None:
            raise RuntimeError(f"haproxy exited with {proxy.returncode}: {read(proxy.log_path)}")
        text = read(proxy.log_path)
        return all(re.search(rf"server replicas/replica{i} succeeded", text) for i in (1, 2, 3))

    wait_for(all_up, 20, "haproxy's first good health check of every replica")
    log(f"replicas on ports {[r.port for r in replicas]}, haproxy on {proxy_port}")

    report_path = os.path.join(work, "load.json")
    load_before = loadavg()
    cpu_start = {p.name: cpu_seconds(p.pid) for p in replicas + [proxy]}
    started = time.monotonic()
    client = processes.start(
        "loadtest",
        [args.cli_binary, "loadtest", "--server", f"127.0.0.1:{proxy_port}", "--input",
         "synthetic:20", "--rate", "30", "--sessions", str(args.sessions), "--ramp_s",
         str(args.ramp_s), "--duration_s", str(args.duration_s), "--json", report_path,
         "--quiet"],
        os.path.join(work, "loadtest.log"))

    victim = replicas[1]
    while time.monotonic() - started < args.kill_after_s:
        if client.poll() is not None:
            raise RuntimeError(f"loadtest ended before the kill: {read(client.log_path)}")
        time.sleep(0.05)
    on_victim = sessions_opened(victim) - sessions_finished(victim)
    before_kill = {r.name: sessions_opened(r) for r in replicas}
    victim_cpu = cpu_seconds(victim.pid)
    victim.send_signal(signal.SIGKILL)
    victim.wait(timeout=10)
    killed_at = time.monotonic() - started
    log(f"SIGKILLed {victim.name} at {killed_at:.1f} s with {on_victim} open sessions "
        f"(sessions opened per replica so far: {before_kill})")

    try:
        client.wait(timeout=args.ramp_s + args.duration_s + 120)
    except subprocess.TimeoutExpired:
        raise RuntimeError("loadtest did not finish in time")
    wall = time.monotonic() - started
    load_after = loadavg()
    survivors = [r for r in replicas if r is not victim]
    cpu = {}
    for p in survivors + [proxy]:
        now = cpu_seconds(p.pid)
        cpu[p.name] = None if now is None else round(100.0 * (now - cpu_start[p.name]) / wall, 1)
    if victim_cpu is not None:
        cpu[victim.name] = round(100.0 * (victim_cpu - cpu_start[victim.name]) / killed_at, 1)
    if client.returncode != 0:
        raise RuntimeError(f"loadtest exited with {client.returncode}: {read(client.log_path)}")
    with open(report_path) as f:
        result = json.load(f)

    opened_after = {r.name: sessions_opened(r) for r in survivors}
    resumed_on = {r.name: opened_after[r.name] - before_kill[r.name] for r in survivors}
    summary = {
        "sessions": args.sessions, "ramp_s": args.ramp_s, "duration_s": args.duration_s,
        "killed": victim.name, "killed_at_s": round(killed_at, 2),
        "sessions_on_killed_replica": on_victim,
        "sessions_opened_before_kill": before_kill,
        "sessions_opened_after_kill_per_survivor": resumed_on,
        "cpu_percent_over_run": cpu,
        "loadavg_before": load_before, "loadavg_after": load_after,
        "loadtest": result,
    }
    print(json.dumps(summary, indent=1), flush=True)
    if args.report:
        with open(args.report, "w") as f:
            json.dump(summary, f, indent=1)

    failures = []
    if on_victim <= 0:
        failures.append(f"no session was on {victim.name} when it was killed: nothing was tested")
    if result["sessions_admitted"] != args.sessions or result["sessions_rejected"] != 0:
        failures.append(f"admitted {result['sessions_admitted']}, rejected "
                        f"{result['sessions_rejected']} of {args.sessions}")
    if result["status_codes"] != {"OK": args.sessions}:
        failures.append(f"final statuses {result['status_codes']}, expected every one OK")
    if result["frames_lost"] != 0 or result["frames_sent"] != result["frames_received"]:
        failures.append(f"sent {result['frames_sent']}, received {result['frames_received']}, "
                        f"lost {result['frames_lost']}")
    if result["frames_unexpected"] != 0:
        failures.append(f"{result['frames_unexpected']} results of frames never sent")
    # Each session on the killed replica resumed at least once (a few may resume twice: an
    # attempt that reached the dying replica before HAProxy marked it down).
    if result["reconnects"] < on_victim:
        failures.append(f"{result['reconnects']} resumes for {on_victim} sessions on the killed "
                        "replica")
    if sum(resumed_on.values()) < on_victim:
        failures.append(f"the survivors opened {resumed_on} sessions after the kill, fewer than "
                        f"the {on_victim} that were on {victim.name}")
    # The health check took the killed replica out (its checks fail at connect).
    if f"Server replicas/{victim.name} is DOWN" not in read(proxy.log_path):
        failures.append(f"haproxy never marked {victim.name} DOWN")
    for replica in survivors:
        if '"event":"session_failed"' in read(replica.log_path):
            failures.append(f"{replica.name} logged session_failed (a refused checkpoint?)")
    for failure in failures:
        log(f"FAIL: {failure}")
    if not failures:
        log(f"ok: {args.sessions} sessions OK, {result['frames_sent']} frames sent and received, "
            f"{result['reconnects']} resumes for {on_victim} killed sessions, "
            f"p99 {result['latency_ms']['p99']} ms")
    return 1 if failures else 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--server_binary", required=True)
    parser.add_argument("--cli_binary", required=True)
    parser.add_argument("--config", required=True, help="deploy/haproxy/haproxy.cfg")
    parser.add_argument("--haproxy", default="", help="the haproxy executable (default: PATH, "
                        "then /usr/sbin)")
    parser.add_argument("--sessions", type=int, default=40)
    parser.add_argument("--ramp_s", type=float, default=2.0)
    parser.add_argument("--duration_s", type=float, default=16.0)
    parser.add_argument("--kill_after_s", type=float, default=8.0,
                        help="SIGKILL the second replica this long after loadtest starts")
    parser.add_argument("--workers", type=int, default=1, help="each replica's --workers")
    parser.add_argument("--report", default="", help="write the summary JSON here")
    parser.add_argument("--keep", action="store_true", help="keep the logs' directory")
    args = parser.parse_args()
    if not 1 <= args.sessions <= 5000:
        parser.error("--sessions: must be in [1, 5000]")
    if not (0 <= args.ramp_s <= 600 and 1 <= args.duration_s <= 3600):
        parser.error("--ramp_s must be in [0, 600] and --duration_s in [1, 3600]")
    if not args.ramp_s < args.kill_after_s < args.ramp_s + args.duration_s:
        parser.error("--kill_after_s: must fall after the ramp and before the run ends")
    args.haproxy = args.haproxy or shutil.which("haproxy") or (
        "/usr/sbin/haproxy" if os.access("/usr/sbin/haproxy", os.X_OK) else "")
    if not args.haproxy:
        print("SKIPPED: haproxy is not installed (apt-get install haproxy; scripts/setup "
              "installs it): the proxy failover test needs a real L7 proxy", flush=True)
        return SKIP
    for path in (args.server_binary, args.cli_binary, args.config):
        if not os.path.exists(path):
            print(f"proxy_failover: {path} does not exist", file=sys.stderr)
            return 1

    def terminated(signum, _frame):  # ctest's timeout, ^C: clean up on the way out
        raise RuntimeError(f"terminated by signal {signum}")

    signal.signal(signal.SIGTERM, terminated)
    signal.signal(signal.SIGINT, terminated)
    work = tempfile.mkdtemp(prefix="mocap_proxy_failover_")
    processes = Processes()
    rc = 1
    try:
        rc = run(args, processes, work)
    except (RuntimeError, OSError, subprocess.TimeoutExpired, KeyError, ValueError) as error:
        log(f"FAIL: {error}")
    finally:
        processes.kill_all()
        if rc != 0 or args.keep:
            log(f"logs in {work}")
            for name in ("haproxy.log", "loadtest.log"):
                path = os.path.join(work, name)
                if rc != 0 and os.path.exists(path):
                    tail = read(path)[-3000:]
                    log(f"--- tail of {name}\n{tail}")
        else:
            shutil.rmtree(work, ignore_errors=True)
    return rc


if __name__ == "__main__":
    sys.exit(main())
