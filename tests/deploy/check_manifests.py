#!/usr/bin/env python3
"""Renders every overlay of deploy/ with `kubectl kustomize` and checks the manifests.

Usage: check_manifests.py [--repo DIR] [--kubectl PATH] [--self_test]
Exit 0 when every overlay renders and passes; otherwise each problem is printed and exit 1.

The expected values come from the sources, not from this file: the server's flag names from
server/main.cc (ABSL_FLAG), the active-sessions metric name from server/server_metrics.cc,
the drain deadline and ports from the rendered flags ConfigMap. --self_test breaks one property
at a time in a copy of the rendered prod manifests and fails unless each break is reported.
"""
import argparse
import copy
import os
import re
import subprocess
import sys

import yaml  # python3-yaml (Debian)

OVERLAYS = ("dev", "prod")
APP = "mocap-refine"


def render(repo, kubectl, overlay):
    path = os.path.join(repo, "deploy", "overlays", overlay)
    result = subprocess.run([kubectl, "kustomize", path], capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"kubectl kustomize {path} failed: {result.stderr.strip()}")
    return [d for d in yaml.safe_load_all(result.stdout) if d]


def server_flag_names(repo):
    text = open(os.path.join(repo, "server", "main.cc")).read()
    names = set(re.findall(r"ABSL_FLAG\(\s*[\w:]+\s*,\s*(\w+)\s*,", text))
    return names | {"flagfile"}  # abseil's own


def active_sessions_metric(repo):
    text = open(os.path.join(repo, "server", "server_metrics.cc")).read()
    names = re.findall(r'\.Name\("(\w+)"\)', text)
    matches = [n for n in names if "active_sessions" in n]
    if len(matches) != 1:
        raise RuntimeError(f"server_metrics.cc: active-sessions metric not found in {names}")
    return matches[0]


def parse_flags(text):
    flags = {}
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        match = re.fullmatch(r"--(\w+)(?:=(.*))?", line)
        flags[match.group(1) if match else line] = match.group(2) if match else None
    return flags


def cpu_cores(quantity):
    quantity = str(quantity)
    return float(quantity[:-1]) / 1000 if quantity.endswith("m") else float(quantity)


def memory_bytes(quantity):
    units = {"Ki": 2**10, "Mi": 2**20, "Gi": 2**30, "K": 1e3, "M": 1e6, "G": 1e9}
    for suffix, factor in units.items():
        if str(quantity).endswith(suffix):
            return float(str(quantity)[:-len(suffix)]) * factor
    return float(quantity)


def image_pinned(image):
    if "@sha256:" in image:
        return True
    name = image.rsplit("/", 1)[-1]
    return ":" in name and name.rsplit(":", 1)[1] not in ("", "latest")


def find(docs, kind, name=None, prefix=None):
    for d in docs:
        if d.get("kind") != kind:
            continue
        doc_name = d["metadata"]["name"]
        if (name is None or doc_name == name) and (prefix is None or doc_name.startswith(prefix)):
            return d
    return None


def port_of(address):
    return int(address.rsplit(":", 1)[1]) if address else None


def check_pod_security(pod, where, problems):
    security = pod.get("securityContext", {})
    if security.get("runAsNonRoot") is not True:
        problems.append(f"{where}: pod securityContext.runAsNonRoot is not true")
    if security.get("runAsUser", 0) == 0:
        problems.append(f"{where}: pod runAsUser is root or unset")
    for c in pod["containers"]:
        sc = c.get("securityContext", {})
        if sc.get("allowPrivilegeEscalation") is not False:
            problems.append(f"{where}/{c['name']}: allowPrivilegeEscalation is not false")
        if sc.get("readOnlyRootFilesystem") is not True:
            problems.append(f"{where}/{c['name']}: readOnlyRootFilesystem is not true")
        if "ALL" not in sc.get("capabilities", {}).get("drop", []):
            problems.append(f"{where}/{c['name']}: capabilities do not drop ALL")
        if sc.get("privileged"):
            problems.append(f"{where}/{c['name']}: privileged")
        if not image_pinned(c.get("image", "")):
            problems.append(f"{where}/{c['name']}: image {c.get('image')!r} not pinned (tag or digest, not latest)")
        resources = c.get("resources", {})
        for kind in ("requests", "limits"):
            for resource in ("cpu", "memory"):
                if resource not in resources.get(kind, {}):
                    problems.append(f"{where}/{c['name']}: no {kind}.{resource}")
        if not problems:
            if cpu_cores(resources["requests"]["cpu"]) > cpu_cores(resources["limits"]["cpu"]):
                problems.append(f"{where}/{c['name']}: cpu request above limit")
            if memory_bytes(resources["requests"]["memory"]) > memory_bytes(resources["limits"]["memory"]):
                problems.append(f"{where}/{c['name']}: memory request above limit")


def check_overlay(overlay, docs, known_flags, metric):
    problems = []
    add = problems.append
    for d in docs:
        if d.get("kind") in ("Deployment", "StatefulSet", "DaemonSet", "Job"):
            check_pod_security(d["spec"]["template"]["spec"], f"{overlay}: {d['kind']}/{d['metadata']['name']}", problems)

    deployment = find(docs, "Deployment", APP)
    if deployment is None:
        return [f"{overlay}: no Deployment {APP}"]
    pod = deployment["spec"]["template"]["spec"]
    pod_labels = deployment["spec"]["template"]["metadata"].get("labels", {})
    server = next((c for c in pod["containers"] if c["name"] == "server"), None)
    if server is None:
        return problems + [f"{overlay}: Deployment {APP} has no container 'server'"]
    where = f"{overlay}: {APP}/server"

    # Flags: the ConfigMap file the server reads with --flagfile.
    flagfile = next((a.split("=", 1)[1] for a in server.get("args", []) if a.startswith("--flagfile=")), None)
    mounts = {m["mountPath"]: m["name"] for m in server.get("volumeMounts", [])}
    volumes = {v["name"]: v for v in pod.get("volumes", [])}
    flags = {}
    if flagfile is None:
        add(f"{where}: no --flagfile argument")
    else:
        directory, key = os.path.split(flagfile)
        volume = volumes.get(mounts.get(directory, ""), {})
        config_map = find(docs, "ConfigMap", volume.get("configMap", {}).get("name", "?"))
        if config_map is None or key not in config_map.get("data", {}):
            add(f"{where}: --flagfile {flagfile} is not a key of a mounted ConfigMap")
        else:
            flags = parse_flags(config_map["data"][key])
    for name in flags:
        if name not in known_flags:
            add(f"{where}: unknown server flag --{name} (not an ABSL_FLAG of server/main.cc)")
    for arg in server.get("args", []):
        name = arg[2:].split("=", 1)[0]
        if name not in known_flags:
            add(f"{where}: unknown server flag in args: {arg}")

    listen, health = flags.get("listen"), flags.get("health_listen")
    if not listen or not listen.startswith("0.0.0.0:"):
        add(f"{where}: --listen={listen} does not listen on the pod IP (0.0.0.0:PORT)")
    if not health or not health.startswith("0.0.0.0:"):
        add(f"{where}: --health_listen={health}: kubelet gRPC probes need a plaintext port on the pod IP")
    health_port = port_of(health)
    container_ports = {p["containerPort"]: p.get("name") for p in server.get("ports", [])}
    for port in (port_of(listen), health_port, port_of(flags.get("metrics_address"))):
        if port is not None and port not in container_ports:
            add(f"{where}: port {port} of the flags is not a containerPort")

    # Probes: native gRPC on the health port.
    for probe_name in ("readinessProbe", "livenessProbe"):
        probe = server.get(probe_name)
        if not probe or "grpc" not in probe:
            add(f"{where}: {probe_name} is not a native grpc probe")
        elif probe["grpc"].get("port") != health_port:
            add(f"{where}: {probe_name} on port {probe['grpc'].get('port')}, health port is {health_port}")
    readiness = server.get("readinessProbe", {}).get("grpc", {})
    if readiness and readiness.get("service") not in ("", None, "mocap.refine.v1.Refiner"):
        add(f"{where}: readiness probe asks for service {readiness.get('service')!r}")

    # Drain: grace > preStop sleep + --drain_timeout_s.
    drain_s = float(flags.get("drain_timeout_s", 10.0))  # the server's default
    command = server.get("lifecycle", {}).get("preStop", {}).get("exec", {}).get("command", [])
    sleep_s = float(command[-1]) if command and command[0].endswith("sleep") else None
    if sleep_s is None:
        add(f"{where}: no preStop sleep")
    grace = pod.get("terminationGracePeriodSeconds", 30)  # Kubernetes' default
    if grace <= (sleep_s or 0) + drain_s:
        add(f"{where}: terminationGracePeriodSeconds {grace} <= preStop {sleep_s} s + drain {drain_s} s")

    # Workers: one per CPU of the limit (0 would count the node's cores).
    limit = server.get("resources", {}).get("limits", {}).get("cpu")
    workers = flags.get("workers")
    if workers is None or int(workers) == 0:
        add(f"{where}: --workers unset or 0 (one per node core, not per container CPU)")
    elif limit is not None and int(workers) > max(1, int(cpu_cores(limit))):
        add(f"{where}: --workers={workers} above the CPU limit {limit}")

    # Headless Service, PDB, Secrets.
    service = find(docs, "Service", APP)
    if service is None or service["spec"].get("clusterIP") != "None":
        add(f"{overlay}: Service {APP} missing or not headless (clusterIP: None)")
    elif any(pod_labels.get(k) != v for k, v in service["spec"].get("selector", {}).items()) \
            or not service["spec"].get("selector"):
        add(f"{overlay}: Service {APP} selector does not select the pods")
    elif port_of(listen) not in [p.get("port") for p in service["spec"]["ports"]]:
        add(f"{overlay}: Service {APP} does not expose the gRPC port")
    pdb = find(docs, "PodDisruptionBudget", APP)
    replicas = deployment["spec"].get("replicas", 1)
    if pdb is None:
        add(f"{overlay}: no PodDisruptionBudget {APP}")
    else:
        labels = pdb["spec"].get("selector", {}).get("matchLabels", {})
        if not labels or any(pod_labels.get(k) != v for k, v in labels.items()):
            add(f"{overlay}: PodDisruptionBudget does not select the pods")
        if "minAvailable" in pdb["spec"] and int(pdb["spec"]["minAvailable"]) >= replicas:
            add(f"{overlay}: PodDisruptionBudget minAvailable blocks every eviction")
        if "maxUnavailable" in pdb["spec"] and int(pdb["spec"]["maxUnavailable"]) < 1:
            add(f"{overlay}: PodDisruptionBudget maxUnavailable < 1 blocks every eviction")
    tls_secret, token_secret = find(docs, "Secret", f"{APP}-tls"), find(docs, "Secret", f"{APP}-tokens")
    if overlay == "prod":
        # prod's Secrets are made out of band: a rendered placeholder would overwrite them.
        for doc in (tls_secret, token_secret):
            if doc is not None:
                add(f"prod: renders Secret {doc['metadata']['name']}: kubectl apply would overwrite the real one")
    else:
        if tls_secret is None or tls_secret.get("type") != "kubernetes.io/tls":
            add(f"{overlay}: no kubernetes.io/tls Secret {APP}-tls")
        if token_secret is None:
            add(f"{overlay}: no Secret {APP}-tokens")

    def mounted_secret_file(path):
        """(the file is a key of the mounted Secret, the mount is optional)"""
        directory, key = os.path.split(path or "")
        volume = volumes.get(mounts.get(directory, ""), {})
        secret = volume.get("secret", {})
        if not secret.get("secretName", "").startswith(APP):
            return False, False
        doc = find(docs, "Secret", secret["secretName"])
        keys = [i["path"] for i in secret.get("items", [])] or list((doc or {}).get("data", {}))
        return key in keys, secret.get("optional", False)

    hpa = find(docs, "HorizontalPodAutoscaler", APP)
    envoy = find(docs, "Deployment", "envoy")
    if overlay == "dev":
        if replicas != 1:
            add(f"dev: {replicas} replicas, want 1")
        for flag in ("tls_cert", "tls_key", "auth_tokens_file"):
            if flag in flags:
                add(f"dev: --{flag} set: dev is plaintext without tokens")
        if envoy is not None or hpa is not None:
            add("dev: has a proxy or an autoscaler")
    if overlay == "prod":
        for flag in ("tls_cert", "tls_key", "auth_tokens_file"):
            found, optional = mounted_secret_file(flags.get(flag))
            if not found:
                add(f"prod: --{flag}={flags.get(flag)} is not a key of a mounted Secret")
            elif optional:
                add(f"prod: the Secret behind --{flag} is optional: a pod could start without it")
        if hpa is None or hpa.get("apiVersion") != "autoscaling/v2":
            add("prod: no autoscaling/v2 HorizontalPodAutoscaler")
        else:
            target = hpa["spec"]["scaleTargetRef"]
            if target.get("kind") != "Deployment" or target.get("name") != APP:
                add(f"prod: HPA targets {target}")
            kinds = {m["type"]: m for m in hpa["spec"].get("metrics", [])}
            pods_metric = kinds.get("Pods", {}).get("pods", {})
            if pods_metric.get("metric", {}).get("name") != metric:
                add(f"prod: HPA Pods metric is {pods_metric.get('metric')}, want {metric} (server_metrics.cc)")
            elif pods_metric.get("target", {}).get("type") != "AverageValue":
                add("prod: HPA sessions target is not an AverageValue per pod")
            if kinds.get("Resource", {}).get("resource", {}).get("name") != "cpu":
                add("prod: HPA has no CPU fallback")
            if hpa["spec"].get("minReplicas", 1) < 2:
                add("prod: HPA minReplicas < 2")
            max_sessions = int(flags.get("max_sessions", 256))
            average = float(pods_metric.get("target", {}).get("averageValue", 0))
            if not 0 < average < max_sessions:
                add(f"prod: sessions target {average} not below --max_sessions {max_sessions}")
        adapter = find(docs, "ConfigMap", prefix=f"{APP}-prometheus-adapter")
        if adapter is None or metric not in yaml.safe_dump(adapter.get("data", {})):
            add(f"prod: no Prometheus adapter rule for {metric}")
        problems.extend(check_envoy(docs, envoy, service, port_of(listen), flags, hpa))
    return problems


def duration_s(value):
    match = re.fullmatch(r"(\d+(?:\.\d+)?)s", str(value))
    return float(match.group(1)) if match else None


def check_envoy(docs, envoy, service, grpc_port, flags, hpa):
    problems = []
    add = problems.append
    if envoy is None:
        return ["prod: no Envoy Deployment"]
    if find(docs, "Service", "envoy") is None:
        add("prod: no Service for Envoy")
    volumes = {v["name"]: v for v in envoy["spec"]["template"]["spec"].get("volumes", [])}
    config_name = next((v["configMap"]["name"] for v in volumes.values() if "configMap" in v), None)
    config_map = find(docs, "ConfigMap", config_name) if config_name else None
    if config_map is None or "envoy.yaml" not in config_map.get("data", {}):
        return problems + ["prod: Envoy's ConfigMap with envoy.yaml is not mounted"]
    config = yaml.safe_load(config_map["data"]["envoy.yaml"])
    listeners = config["static_resources"]["listeners"]
    clusters = {c["name"]: c for c in config["static_resources"]["clusters"]}
    refiner_routes = []
    for listener in listeners:
        for chain in listener["filter_chains"]:
            for f in chain["filters"]:
                hcm = f["typed_config"]
                routes = [r for vh in hcm.get("route_config", {}).get("virtual_hosts", [])
                          for r in vh["routes"] if "Refiner" in r["match"].get("prefix", "")]
                if not routes:
                    continue
                if "transport_socket" not in chain:
                    add("prod: Envoy's gRPC listener has no TLS")
                idle = duration_s(hcm.get("stream_idle_timeout", "300s"))  # Envoy's default 5 min
                if idle is None or (0 < idle < 3600):
                    add(f"prod: Envoy stream_idle_timeout {hcm.get('stream_idle_timeout', '300s (default)')} below an hour")
                refiner_routes += routes
    if not refiner_routes:
        return problems + ["prod: no Envoy route for /mocap.refine.v1.Refiner/"]
    for r in refiner_routes:
        action = r["route"]
        if duration_s(action.get("timeout", "15s")) != 0:  # Envoy's default 15 s
            add(f"prod: Envoy route timeout {action.get('timeout', '15s (default)')}, want 0s (off)")
        if 0 < (duration_s(action.get("idle_timeout", "0s")) or 0) < 3600:
            add("prod: Envoy route idle_timeout below an hour")
        cluster = clusters.get(action.get("cluster"))
        if cluster is None:
            add(f"prod: Envoy route to unknown cluster {action.get('cluster')}")
            continue
        if not any("grpc_health_check" in h for h in cluster.get("health_checks", [])):
            add("prod: Envoy upstream cluster has no gRPC health check")
        if cluster.get("lb_policy") not in ("LEAST_REQUEST", "ROUND_ROBIN", "RANDOM"):
            add(f"prod: Envoy lb_policy {cluster.get('lb_policy')} does not balance each stream")
        if cluster.get("type") != "STRICT_DNS":
            add("prod: Envoy cluster is not STRICT_DNS over the headless Service")
        options = cluster.get("typed_extension_protocol_options", {})
        if "http2_protocol_options" not in yaml.safe_dump(options):
            add("prod: Envoy upstream is not HTTP/2")
        if "tls_cert" in flags and "transport_socket" not in cluster:
            add("prod: server has TLS but Envoy's upstream is plaintext")
        namespace = service["metadata"].get("namespace", "default") if service else "?"
        want = f"{service['metadata']['name'] if service else '?'}.{namespace}.svc.cluster.local"
        addresses = [e["endpoint"]["address"]["socket_address"]
                     for ep in cluster["load_assignment"]["endpoints"] for e in ep["lb_endpoints"]]
        if not any(a["address"] == want and a["port_value"] == grpc_port for a in addresses):
            add(f"prod: Envoy upstream {addresses} is not {want}:{grpc_port}")
        limits = cluster.get("circuit_breakers", {}).get("thresholds", [{}])[0]
        needed = int(flags.get("max_sessions", 256)) * (hpa["spec"]["maxReplicas"] if hpa else 1)
        if limits.get("max_requests", 1024) < needed:  # Envoy's default 1024
            add(f"prod: Envoy max_requests {limits.get('max_requests', 1024)} < {needed} open sessions")
    return problems


def self_test(prod, known_flags, metric):
    """Each mutation must produce at least one problem; the unmutated docs none."""
    def server(docs):
        return find(docs, "Deployment", APP)["spec"]["template"]["spec"]["containers"][0]

    def pod(docs):
        return find(docs, "Deployment", APP)["spec"]["template"]["spec"]

    def flags_cm(docs):
        return find(docs, "ConfigMap", f"{APP}-flags")["data"]

    def envoy_cfg(docs, edit):
        cm = next(d for d in docs if d["kind"] == "ConfigMap" and d["metadata"]["name"].startswith("envoy-config"))
        config = yaml.safe_load(cm["data"]["envoy.yaml"])
        edit(config)
        cm["data"]["envoy.yaml"] = yaml.safe_dump(config)

    def refiner_route(config):
        hcm = config["static_resources"]["listeners"][1]["filter_chains"][0]["filters"][0]["typed_config"]
        return hcm, hcm["route_config"]["virtual_hosts"][0]["routes"][0]["route"]

    mutations = {
        "image latest": lambda d: server(d).update(image="ghcr.io/mocap-refine/mocap-refine:latest"),
        "image untagged": lambda d: server(d).update(image="ghcr.io/mocap-refine/mocap-refine"),
        "envoy image latest": lambda d: find(d, "Deployment", "envoy")["spec"]["template"]["spec"]["containers"][0].update(image="envoyproxy/envoy:latest"),
        "liveness on gRPC port": lambda d: server(d)["livenessProbe"]["grpc"].update(port=50051),
        "readiness http": lambda d: server(d).update(readinessProbe={"httpGet": {"port": 50052}}),
        "grace = drain": lambda d: pod(d).update(terminationGracePeriodSeconds=45),
        "drain longer": lambda d: flags_cm(d).update({"server.flags": flags_cm(d)["server.flags"].replace("--drain_timeout_s=45", "--drain_timeout_s=120")}),
        "no preStop": lambda d: server(d).pop("lifecycle"),
        "root": lambda d: pod(d)["securityContext"].update(runAsUser=0),
        "runAsNonRoot off": lambda d: pod(d)["securityContext"].pop("runAsNonRoot"),
        "writable root": lambda d: server(d)["securityContext"].update(readOnlyRootFilesystem=False),
        "escalation": lambda d: server(d)["securityContext"].pop("allowPrivilegeEscalation"),
        "no limits": lambda d: server(d)["resources"].pop("limits"),
        "typo flag": lambda d: flags_cm(d).update({"server.flags": flags_cm(d)["server.flags"] + "\n--drain_timeout=3\n"}),
        "health on loopback": lambda d: flags_cm(d).update({"server.flags": flags_cm(d)["server.flags"].replace("--health_listen=0.0.0.0:", "--health_listen=127.0.0.1:")}),
        "not headless": lambda d: find(d, "Service", APP)["spec"].pop("clusterIP"),
        "no PDB": lambda d: d.remove(find(d, "PodDisruptionBudget", APP)),
        "HPA metric name": lambda d: find(d, "HorizontalPodAutoscaler", APP)["spec"]["metrics"][0]["pods"]["metric"].update(name="active_sessions"),
        "HPA no CPU": lambda d: find(d, "HorizontalPodAutoscaler", APP)["spec"]["metrics"].pop(1),
        "tokens optional": lambda d: pod(d)["volumes"][2]["secret"].update(optional=True),
        "tls key not mounted": lambda d: pod(d)["volumes"][1]["secret"]["items"].pop(1),
        "placeholder Secret": lambda d: d.append({"apiVersion": "v1", "kind": "Secret", "metadata": {"name": f"{APP}-tokens"}, "data": {"tokens": ""}}),
        "route timeout default": lambda d: envoy_cfg(d, lambda c: refiner_route(c)[1].pop("timeout")),
        "stream idle default": lambda d: envoy_cfg(d, lambda c: refiner_route(c)[0].pop("stream_idle_timeout")),
        "no upstream health check": lambda d: envoy_cfg(d, lambda c: c["static_resources"]["clusters"][0].pop("health_checks")),
        "circuit breaker default": lambda d: envoy_cfg(d, lambda c: c["static_resources"]["clusters"][0].pop("circuit_breakers")),
    }
    failures = []
    baseline = check_overlay("prod", copy.deepcopy(prod), known_flags, metric)
    if baseline:
        failures.append(f"unmutated prod has problems: {baseline}")
    for name, mutate in mutations.items():
        docs = copy.deepcopy(prod)
        mutate(docs)
        problems = check_overlay("prod", docs, known_flags, metric)
        print(f"  {name}: {problems[0] if problems else 'NOT DETECTED'}")
        if not problems:
            failures.append(f"mutation '{name}' not detected")
    return failures


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repo", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
    parser.add_argument("--kubectl", default="kubectl")
    parser.add_argument("--self_test", action="store_true")
    args = parser.parse_args()
    known_flags = server_flag_names(args.repo)
    metric = active_sessions_metric(args.repo)
    problems, rendered = [], {}
    for overlay in OVERLAYS:
        try:
            rendered[overlay] = render(args.repo, args.kubectl, overlay)
        except RuntimeError as error:
            problems.append(str(error))
            continue
        found = check_overlay(overlay, rendered[overlay], known_flags, metric)
        kinds = sorted({d["kind"] for d in rendered[overlay]})
        print(f"{overlay}: {len(rendered[overlay])} objects ({', '.join(kinds)}): "
              f"{'OK' if not found else f'{len(found)} problems'}")
        problems += found
    if args.self_test and "prod" in rendered:
        print("self test (each break must be reported):")
        problems += self_test(rendered["prod"], known_flags, metric)
    for p in problems:
        print("FAIL:", p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
