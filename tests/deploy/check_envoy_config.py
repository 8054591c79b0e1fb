#!/usr/bin/env python3
"""Validates Envoy's bootstrap config of the prod overlay without Envoy (it is not in Debian).

Usage: check_envoy_config.py [--repo DIR] [--self_test]
Exit 0 when the config passes; otherwise each problem is printed and exit 1.

Three kinds of check on deploy/overlays/prod/envoy-config.yaml:

1. Schema. The YAML is loaded strictly (a duplicate key is an error: PyYAML would keep the
   last one silently) and walked against SCHEMA below, a transcription of the fields of Envoy
   v1.28's v3 API (envoyproxy.io "API reference", the proto files under api/envoy/) for the
   messages this config uses. Envoy rejects a config with an unknown field, so a misspelt
   field (stream_idle_timout) fails here as it would fail at Envoy's start; so does an unknown
   `@type`, a wrong value type, a malformed Duration (protobuf JSON: "3600s", not "1h") or an
   enum value that does not exist. A field that Envoy has but SCHEMA lacks is reported too:
   check it against the API reference and add it.
2. References. Every route's cluster exists; load_assignment names its cluster; the health
   check filter names existing clusters; the router is the last HTTP filter of every chain
   (Envoy refuses a terminal filter elsewhere); every listener port is a containerPort of the
   Envoy Deployment (envoy.yaml) and the Service's and probes' named ports point at the right
   listeners; --config-path is the mounted ConfigMap key that the kustomization generates from
   this file; every `filename` lies under a volume mount, the TLS ones are keys of the TLS
   Secret; the admin interface listens on loopback only.
3. The properties issue 7 names, for hour-long gRPC streams: the Refiner route's `timeout` is
   0 (Envoy's default 15 s would end every stream) and its idle timeout, the connection
   manager's stream idle timeout (default 5 min) and connection idle timeout are at least an
   hour, with no max_stream_duration; downstream HTTP/2; upstreams health-checked over gRPC
   (grpc.health.v1) for the service declared in proto/mocap/refine/v1/refiner.proto; HTTP/2
   to the upstream; balancing of each new stream (a per-request lb_policy over STRICT_DNS of
   the headless Service).

--self_test breaks the config once per kind of mistake (in memory) and fails unless each
break is reported and the unbroken config passes.
"""
import argparse
import copy
import os
import re
import sys

import yaml  # python3-yaml (Debian)

# Value types: a message name (a key of SCHEMA), one of the scalars, ("list", T), ("map", T)
# (string keys), ("enum", values), ANY (a google.protobuf.Any: "@type" names the message).
DUR, UINT, INT, NUM, BOOL, STR, ANY = "Duration", "uint", "int", "number", "bool", "string", "Any"


def L(t):
    return ("list", t)


def M(t):
    return ("map", t)


def E(*values):
    return ("enum", values)


SCHEMA = {
    "Bootstrap": {
        "node": "Node", "static_resources": "StaticResources", "admin": "Admin",
        "dynamic_resources": ANY, "cluster_manager": ANY, "layered_runtime": ANY,
        "overload_manager": ANY, "stats_flush_interval": DUR, "stats_sinks": L(ANY),
    },
    "Node": {"id": STR, "cluster": STR},
    "Admin": {"address": "Address", "access_log": L(ANY), "profile_path": STR,
              "ignore_global_conn_limit": BOOL},
    "StaticResources": {"listeners": L("Listener"), "clusters": L("Cluster"), "secrets": L(ANY)},
    "Address": {"socket_address": "SocketAddress", "pipe": ANY, "envoy_internal_address": ANY},
    "SocketAddress": {"protocol": E("TCP", "UDP"), "address": STR, "port_value": UINT,
                      "named_port": STR, "resolver_name": STR, "ipv4_compat": BOOL},
    "Listener": {
        "name": STR, "address": "Address", "stat_prefix": STR, "filter_chains": L("FilterChain"),
        "default_filter_chain": "FilterChain", "per_connection_buffer_limit_bytes": UINT,
        "listener_filters": L("Filter"), "listener_filters_timeout": DUR,
        "drain_type": E("DEFAULT", "MODIFY_ONLY"), "socket_options": L(ANY),
        "enable_reuse_port": BOOL, "bind_to_port": BOOL, "access_log": L(ANY),
        "tcp_backlog_size": UINT, "ignore_global_conn_limit": BOOL,
    },
    "FilterChain": {"filter_chain_match": ANY, "filters": L("Filter"),
                    "transport_socket": "TransportSocket", "transport_socket_connect_timeout": DUR,
                    "name": STR},
    "Filter": {"name": STR, "typed_config": ANY},
    "TransportSocket": {"name": STR, "typed_config": ANY},
    "HttpConnectionManager": {
        "codec_type": E("AUTO", "HTTP1", "HTTP2", "HTTP3"), "stat_prefix": STR,
        "route_config": "RouteConfiguration", "rds": ANY, "http_filters": L("HttpFilter"),
        "common_http_protocol_options": "HttpProtocolOptions",
        "http_protocol_options": "Http1ProtocolOptions",
        "http2_protocol_options": "Http2ProtocolOptions", "server_name": STR,
        "max_request_headers_kb": UINT, "stream_idle_timeout": DUR, "request_timeout": DUR,
        "request_headers_timeout": DUR, "drain_timeout": DUR, "delayed_close_timeout": DUR,
        "access_log": L(ANY), "use_remote_address": BOOL, "xff_num_trusted_hops": UINT,
        "generate_request_id": BOOL, "normalize_path": BOOL, "merge_slashes": BOOL,
        "stream_error_on_invalid_http_message": BOOL, "strip_any_host_port": BOOL,
        "forward_client_cert_details": E("SANITIZE", "FORWARD_ONLY", "APPEND_FORWARD",
                                         "SANITIZE_SET", "ALWAYS_FORWARD_ONLY"),
    },
    "HttpProtocolOptions": {
        "idle_timeout": DUR, "max_connection_duration": DUR, "max_headers_count": UINT,
        "max_stream_duration": DUR, "max_requests_per_connection": UINT,
        "headers_with_underscores_action": E("ALLOW", "REJECT_REQUEST", "DROP_HEADER"),
    },
    "Http1ProtocolOptions": {"allow_absolute_url": BOOL, "accept_http_10": BOOL,
                             "default_host_for_http_10": STR},
    "Http2ProtocolOptions": {
        "hpack_table_size": UINT, "max_concurrent_streams": UINT,
        "initial_stream_window_size": UINT, "initial_connection_window_size": UINT,
        "allow_connect": BOOL, "allow_metadata": BOOL, "max_outbound_frames": UINT,
        "max_outbound_control_frames": UINT, "connection_keepalive": "KeepaliveSettings",
        "override_stream_error_on_invalid_http_message": BOOL,
    },
    "KeepaliveSettings": {"interval": DUR, "timeout": DUR, "interval_jitter": "Percent",
                          "connection_idle_interval": DUR},
    "Percent": {"value": NUM},
    "RouteConfiguration": {
        "name": STR, "virtual_hosts": L("VirtualHost"), "internal_only_headers": L(STR),
        "validate_clusters": BOOL, "max_direct_response_body_size_bytes": UINT,
        "request_headers_to_add": L(ANY), "response_headers_to_add": L(ANY),
        "request_headers_to_remove": L(STR), "response_headers_to_remove": L(STR),
    },
    "VirtualHost": {
        "name": STR, "domains": L(STR), "routes": L("Route"),
        "require_tls": E("NONE", "EXTERNAL_ONLY", "ALL"), "retry_policy": ANY,
        "request_headers_to_add": L(ANY), "response_headers_to_add": L(ANY),
        "request_headers_to_remove": L(STR), "response_headers_to_remove": L(STR),
        "typed_per_filter_config": M(ANY),
    },
    "Route": {"name": STR, "match": "RouteMatch", "route": "RouteAction", "redirect": ANY,
              "direct_response": "DirectResponseAction", "metadata": ANY, "decorator": ANY,
              "typed_per_filter_config": M(ANY), "request_headers_to_add": L(ANY),
              "response_headers_to_add": L(ANY), "request_headers_to_remove": L(STR),
              "response_headers_to_remove": L(STR), "stat_prefix": STR},
    "RouteMatch": {"prefix": STR, "path": STR, "safe_regex": ANY, "path_separated_prefix": STR,
                   "case_sensitive": BOOL, "headers": L("HeaderMatcher"),
                   "query_parameters": L(ANY), "grpc": "GrpcRouteMatchOptions"},
    "GrpcRouteMatchOptions": {},
    "RouteAction": {
        "cluster": STR, "cluster_header": STR, "weighted_clusters": ANY,
        "cluster_not_found_response_code": E("SERVICE_UNAVAILABLE", "NOT_FOUND",
                                             "INTERNAL_SERVER_ERROR"),
        "prefix_rewrite": STR, "host_rewrite_literal": STR, "auto_host_rewrite": BOOL,
        "timeout": DUR, "idle_timeout": DUR, "retry_policy": ANY, "priority": E("DEFAULT", "HIGH"),
        "hash_policy": L(ANY), "max_grpc_timeout": DUR, "grpc_timeout_offset": DUR,
        "max_stream_duration": "MaxStreamDuration",
    },
    "MaxStreamDuration": {"max_stream_duration": DUR, "grpc_timeout_header_max": DUR,
                          "grpc_timeout_header_offset": DUR},
    "DirectResponseAction": {"status": UINT, "body": "DataSource"},
    "DataSource": {"filename": STR, "inline_bytes": STR, "inline_string": STR,
                   "environment_variable": STR},
    "HttpFilter": {"name": STR, "typed_config": ANY, "is_optional": BOOL, "disabled": BOOL},
    "HealthCheckFilter": {"pass_through_mode": BOOL, "cache_time": DUR,
                          "cluster_min_healthy_percentages": M("Percent"),
                          "headers": L("HeaderMatcher")},
    "HeaderMatcher": {"name": STR, "exact_match": STR, "prefix_match": STR, "suffix_match": STR,
                      "contains_match": STR, "present_match": BOOL, "safe_regex_match": ANY,
                      "string_match": "StringMatcher", "invert_match": BOOL,
                      "treat_missing_header_as_empty": BOOL},
    "StringMatcher": {"exact": STR, "prefix": STR, "suffix": STR, "contains": STR,
                      "safe_regex": ANY, "ignore_case": BOOL},
    "Router": {"dynamic_stats": BOOL, "start_child_span": BOOL, "upstream_log": L(ANY),
               "suppress_envoy_headers": BOOL, "strict_check_headers": L(STR),
               "respect_expected_rq_timeout": BOOL,
               "suppress_grpc_request_failure_code_stats": BOOL},
    "DownstreamTlsContext": {"common_tls_context": "CommonTlsContext",
                             "require_client_certificate": BOOL, "require_sni": BOOL,
                             "session_timeout": DUR,
                             "disable_stateless_session_resumption": BOOL},
    "UpstreamTlsContext": {"common_tls_context": "CommonTlsContext", "sni": STR,
                           "allow_renegotiation": BOOL, "max_session_keys": UINT},
    "CommonTlsContext": {"tls_params": "TlsParameters", "tls_certificates": L("TlsCertificate"),
                         "validation_context": "CertificateValidationContext",
                         "alpn_protocols": L(STR), "tls_certificate_sds_secret_configs": L(ANY),
                         "validation_context_sds_secret_config": ANY},
    "TlsParameters": {
        "tls_minimum_protocol_version": E("TLS_AUTO", "TLSv1_0", "TLSv1_1", "TLSv1_2", "TLSv1_3"),
        "tls_maximum_protocol_version": E("TLS_AUTO", "TLSv1_0", "TLSv1_1", "TLSv1_2", "TLSv1_3"),
        "cipher_suites": L(STR), "ecdh_curves": L(STR)},
    "TlsCertificate": {"certificate_chain": "DataSource", "private_key": "DataSource",
                       "password": "DataSource", "watched_directory": ANY},
    "CertificateValidationContext": {
        "trusted_ca": "DataSource", "watched_directory": ANY, "verify_certificate_spki": L(STR),
        "verify_certificate_hash": L(STR), "match_typed_subject_alt_names": L("SanMatcher"),
        "crl": "DataSource", "allow_expired_certificate": BOOL, "max_verify_depth": UINT,
        "trust_chain_verification": E("VERIFY_TRUST_CHAIN", "ACCEPT_UNTRUSTED")},
    "SanMatcher": {"san_type": E("SAN_TYPE_UNSPECIFIED", "EMAIL", "DNS", "URI", "IP_ADDRESS",
                                 "OTHER_NAME"),
                   "matcher": "StringMatcher", "oid": STR},
    "Cluster": {
        "name": STR, "alt_stat_name": STR,
        "type": E("STATIC", "STRICT_DNS", "LOGICAL_DNS", "EDS", "ORIGINAL_DST"),
        "connect_timeout": DUR, "per_connection_buffer_limit_bytes": UINT,
        "lb_policy": E("ROUND_ROBIN", "LEAST_REQUEST", "RING_HASH", "RANDOM", "MAGLEV",
                       "CLUSTER_PROVIDED", "LOAD_BALANCING_POLICY_CONFIG"),
        "load_assignment": "ClusterLoadAssignment", "health_checks": L("HealthCheck"),
        "circuit_breakers": "CircuitBreakers", "typed_extension_protocol_options": M(ANY),
        "dns_refresh_rate": DUR, "dns_failure_refresh_rate": ANY, "respect_dns_ttl": BOOL,
        "dns_lookup_family": E("AUTO", "V4_ONLY", "V6_ONLY", "V4_PREFERRED", "ALL"),
        "outlier_detection": "OutlierDetection", "cleanup_interval": DUR,
        "least_request_lb_config": ANY, "round_robin_lb_config": ANY, "common_lb_config": ANY,
        "transport_socket": "TransportSocket", "metadata": ANY,
        "close_connections_on_host_health_failure": BOOL,
        "ignore_health_on_host_removal": BOOL, "track_cluster_stats": ANY,
        "preconnect_policy": ANY, "wait_for_warm_on_init": BOOL,
        # Deprecated in v3 (typed_extension_protocol_options replaces them), still accepted.
        "http2_protocol_options": "Http2ProtocolOptions",
        "http_protocol_options": "Http1ProtocolOptions",
    },
    "ClusterLoadAssignment": {"cluster_name": STR, "endpoints": L("LocalityLbEndpoints"),
                              "policy": ANY},
    "LocalityLbEndpoints": {"locality": ANY, "lb_endpoints": L("LbEndpoint"),
                            "load_balancing_weight": UINT, "priority": UINT},
    "LbEndpoint": {"endpoint": "Endpoint", "health_status": STR, "metadata": ANY,
                   "load_balancing_weight": UINT},
    "Endpoint": {"address": "Address", "health_check_config": ANY, "hostname": STR},
    "CircuitBreakers": {"thresholds": L("Thresholds"), "per_host_thresholds": L("Thresholds")},
    "Thresholds": {"priority": E("DEFAULT", "HIGH"), "max_connections": UINT,
                   "max_pending_requests": UINT, "max_requests": UINT, "max_retries": UINT,
                   "retry_budget": ANY, "track_remaining": BOOL, "max_connection_pools": UINT},
    "HealthCheck": {
        "timeout": DUR, "interval": DUR, "initial_jitter": DUR, "interval_jitter": DUR,
        "interval_jitter_percent": UINT, "unhealthy_threshold": UINT, "healthy_threshold": UINT,
        "reuse_connection": BOOL, "http_health_check": ANY, "tcp_health_check": ANY,
        "grpc_health_check": "GrpcHealthCheck", "custom_health_check": ANY,
        "no_traffic_interval": DUR, "no_traffic_healthy_interval": DUR,
        "unhealthy_interval": DUR, "unhealthy_edge_interval": DUR, "healthy_edge_interval": DUR,
        "event_log_path": STR, "always_log_health_check_failures": BOOL, "tls_options": ANY,
    },
    "GrpcHealthCheck": {"service_name": STR, "authority": STR, "initial_metadata": L(ANY)},
    "OutlierDetection": {
        "consecutive_5xx": UINT, "interval": DUR, "base_ejection_time": DUR,
        "max_ejection_percent": UINT, "enforcing_consecutive_5xx": UINT,
        "enforcing_success_rate": UINT, "success_rate_minimum_hosts": UINT,
        "success_rate_request_volume": UINT, "success_rate_stdev_factor": UINT,
        "consecutive_gateway_failure": UINT, "enforcing_consecutive_gateway_failure": UINT,
        "split_external_local_origin_errors": BOOL, "consecutive_local_origin_failure": UINT,
        "max_ejection_time": DUR, "successful_active_health_check_uneject_host": BOOL,
    },
    "UpstreamHttpProtocolOptions": {
        "common_http_protocol_options": "HttpProtocolOptions",
        "explicit_http_config": "ExplicitHttpConfig", "use_downstream_protocol_config": ANY,
        "auto_config": ANY, "http_filters": L("HttpFilter"),
    },
    "ExplicitHttpConfig": {"http_protocol_options": "Http1ProtocolOptions",
                           "http2_protocol_options": "Http2ProtocolOptions",
                           "http3_protocol_options": ANY},
}

TYPE_PREFIX = "type.googleapis.com/"
# The Any payloads this config may carry: type URL -> SCHEMA message.
TYPES = {
    "envoy.extensions.filters.network.http_connection_manager.v3.HttpConnectionManager":
        "HttpConnectionManager",
    "envoy.extensions.filters.http.router.v3.Router": "Router",
    "envoy.extensions.filters.http.health_check.v3.HealthCheck": "HealthCheckFilter",
    "envoy.extensions.transport_sockets.tls.v3.DownstreamTlsContext": "DownstreamTlsContext",
    "envoy.extensions.transport_sockets.tls.v3.UpstreamTlsContext": "UpstreamTlsContext",
    "envoy.extensions.upstreams.http.v3.HttpProtocolOptions": "UpstreamHttpProtocolOptions",
}
ROUTER = "envoy.extensions.filters.http.router.v3.Router"
UPSTREAM_HTTP = "envoy.extensions.upstreams.http.v3.HttpProtocolOptions"
# Envoy's documented defaults the properties compare against.
DEFAULT_ROUTE_TIMEOUT_S = 15.0
DEFAULT_STREAM_IDLE_S = 300.0
HOUR_S = 3600.0
PER_STREAM_LB = ("LEAST_REQUEST", "ROUND_ROBIN", "RANDOM")
DURATION = re.compile(r"-?\d+(\.\d{1,9})?s")


class UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a mapping with a repeated key."""


def _construct_mapping(loader, node, deep=False):
    keys = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in keys:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark)
        keys.add(key)
    return loader.construct_mapping(node, deep)


UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                _construct_mapping)


def duration_s(value):
    return float(value[:-1])


def validate(value, vtype, path, problems):
    """Checks value against vtype (see SCHEMA); appends a line per problem."""
    def bad(what):
        problems.append(f"schema: {path}: {what}")

    if isinstance(vtype, tuple):
        kind, inner = vtype
        if kind == "list":
            if not isinstance(value, list):
                return bad(f"want a list, got {type(value).__name__}")
            for i, item in enumerate(value):
                validate(item, inner, f"{path}[{i}]", problems)
        elif kind == "map":
            if not isinstance(value, dict):
                return bad(f"want a map, got {type(value).__name__}")
            for key, item in value.items():
                validate(item, inner, f"{path}.{key}", problems)
        elif kind == "enum":
            if value not in inner:
                bad(f"{value!r} is not one of {', '.join(inner)}")
        return None
    if vtype == DUR:
        if not isinstance(value, str) or not DURATION.fullmatch(value):
            bad(f"{value!r} is not a protobuf Duration like \"5s\" or \"0.25s\"")
    elif vtype in (UINT, INT):
        if isinstance(value, bool) or not isinstance(value, int) or (vtype == UINT and value < 0):
            bad(f"{value!r} is not a{' non-negative' if vtype == UINT else 'n'} integer")
    elif vtype == NUM:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            bad(f"{value!r} is not a number")
    elif vtype == BOOL:
        if not isinstance(value, bool):
            bad(f"{value!r} is not true or false")
    elif vtype == STR:
        if not isinstance(value, str):
            bad(f"{value!r} is not a string")
    elif vtype == ANY:
        if not isinstance(value, dict):
            return bad("want a map")
        url = value.get("@type")
        if url is None:
            return None  # an Any this config leaves opaque (e.g. access logs): not checked
        name = url[len(TYPE_PREFIX):] if url.startswith(TYPE_PREFIX) else None
        if name not in TYPES:
            return bad(f"unknown @type {url!r}")
        body = {k: v for k, v in value.items() if k != "@type"}
        validate(body, TYPES[name], path, problems)
    else:
        fields = SCHEMA[vtype]
        if not isinstance(value, dict):
            return bad(f"want a {vtype} map, got {type(value).__name__}")
        for key, item in value.items():
            if key not in fields:
                bad(f"unknown field {key!r} of {vtype}")
            else:
                validate(item, fields[key], f"{path}.{key}", problems)
    return None


def any_type(value):
    url = value.get("@type", "") if isinstance(value, dict) else ""
    return url[len(TYPE_PREFIX):]


def walk(value, path=""):
    """Yields (path, key, value) of every mapping entry in value."""
    if isinstance(value, dict):
        for key, item in value.items():
            yield path, key, item
            yield from walk(item, f"{path}.{key}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from walk(item, f"{path}[{i}]")


def connection_managers(config):
    """(listener, filter chain, HttpConnectionManager body) of every listener."""
    for listener in config.get("static_resources", {}).get("listeners", []):
        for chain in listener.get("filter_chains", []):
            for f in chain.get("filters", []):
                if any_type(f.get("typed_config")).endswith("HttpConnectionManager"):
                    yield listener, chain, f["typed_config"]


def refiner_service(repo):
    text = open(os.path.join(repo, "proto", "mocap", "refine", "v1", "refiner.proto")).read()
    package = re.search(r"^package\s+([\w.]+);", text, re.M).group(1)
    service = re.search(r"^service\s+(\w+)", text, re.M).group(1)
    return f"{package}.{service}"


def load_deployment(repo):
    """The Envoy Deployment and Service of envoy.yaml and the kustomization's generated key."""
    prod = os.path.join(repo, "deploy", "overlays", "prod")
    docs = [d for d in yaml.safe_load_all(open(os.path.join(prod, "envoy.yaml"))) if d]
    deployment = next(d for d in docs if d["kind"] == "Deployment")
    service = next(d for d in docs if d["kind"] == "Service")
    kustomization = yaml.safe_load(open(os.path.join(prod, "kustomization.yaml")))
    generated = {}
    for generator in kustomization.get("configMapGenerator", []):
        for entry in generator.get("files", []):
            key, _, source = entry.partition("=")
            generated[source or key] = (generator["name"], key)
    return deployment, service, generated


def check(config, deployment, service, generated, refiner, config_file="envoy-config.yaml"):
    problems = []
    add = problems.append
    validate(config, "Bootstrap", "bootstrap", problems)
    if problems:
        return problems  # the checks below assume the shape the schema guarantees
    clusters = {c["name"]: c for c in config.get("static_resources", {}).get("clusters", [])}
    listeners = config.get("static_resources", {}).get("listeners", [])

    # --- references ---
    for name, cluster in clusters.items():
        assigned = cluster.get("load_assignment", {}).get("cluster_name")
        if assigned != name:
            add(f"cluster {name}: load_assignment.cluster_name is {assigned!r}")
    for path, key, value in walk(config):
        if key == "route" and isinstance(value, dict) and "cluster" in value:
            if value["cluster"] not in clusters:
                add(f"{path}: route to unknown cluster {value['cluster']!r}")
        if key == "cluster_min_healthy_percentages":
            for name in value:
                if name not in clusters:
                    add(f"{path}: health check filter names unknown cluster {name!r}")
        if key == "http_filters":
            routers = [i for i, f in enumerate(value) if any_type(f.get("typed_config")) == ROUTER]
            if routers != [len(value) - 1]:
                add(f"{path}: the router must be the last HTTP filter, and only there")
    spec = deployment["spec"]["template"]["spec"]
    container = spec["containers"][0]
    ports = {p["name"]: p["containerPort"] for p in container.get("ports", [])}
    listener_ports = {}
    for listener in listeners:
        port = listener["address"]["socket_address"]["port_value"]
        if port in listener_ports.values():
            add(f"listener {listener['name']}: port {port} used twice")
        listener_ports[listener["name"]] = port
        if port not in ports.values():
            add(f"listener {listener['name']}: port {port} is not a containerPort of Envoy")
    grpc_listeners = [l["name"] for l, _, hcm in connection_managers(config)
                      if any(r.get("match", {}).get("prefix", "").startswith(f"/{refiner}/")
                             for vh in hcm["route_config"]["virtual_hosts"]
                             for r in vh["routes"])]
    for svc_port in service["spec"]["ports"]:
        target = ports.get(svc_port["targetPort"], svc_port["targetPort"])
        if [n for n in grpc_listeners if listener_ports[n] == target] == []:
            add(f"Service port {svc_port['port']} targets {svc_port['targetPort']} ({target}), "
                "not the listener that routes the Refiner")
    for probe in ("readinessProbe", "livenessProbe"):
        get = container.get(probe, {}).get("httpGet")
        if get:
            port = ports.get(get["port"], get["port"])
            owners = [n for n, p in listener_ports.items() if p == port]
            routed = [r for l in listeners if l["name"] in owners for _, k, r in walk(l)
                      if k == "match" and isinstance(r, dict) and r.get("path") == get["path"]]
            if not routed:
                add(f"{probe}: {get['path']} on port {get['port']} is answered by no listener")
    mounts = {m["mountPath"].rstrip("/"): m["name"] for m in container.get("volumeMounts", [])}
    volumes = {v["name"]: v for v in spec.get("volumes", [])}
    args = container.get("args", [])
    config_path = args[args.index("--config-path") + 1] if "--config-path" in args else None
    generator = generated.get(config_file)
    if generator is None:
        add(f"the kustomization generates no ConfigMap from {config_file}")
    elif config_path is None:
        add("Envoy has no --config-path")
    else:
        directory, key = os.path.split(config_path)
        volume = volumes.get(mounts.get(directory), {})
        if (volume.get("configMap", {}).get("name") != generator[0] or key != generator[1]):
            add(f"--config-path {config_path} is not the key {generator[1]} of the mounted "
                f"ConfigMap {generator[0]}")
    admin = config.get("admin", {}).get("address", {}).get("socket_address", {})
    if admin and admin.get("address") not in ("127.0.0.1", "::1"):
        add(f"admin interface on {admin.get('address')}: it must listen on loopback only")
    for path, key, value in walk(config):
        if key != "filename":
            continue
        directory = max((m for m in mounts if value.startswith(m + "/")), key=len, default=None)
        if directory is None:
            add(f"{path}: {value} lies under no volume mount of Envoy")
            continue
        secret = volumes.get(mounts[directory], {}).get("secret")
        if secret and secret.get("items"):
            keys = {item["path"] for item in secret["items"]}
        elif secret:
            keys = {"tls.crt", "tls.key", "ca.crt"}  # the kubernetes.io/tls Secret's keys
        else:
            keys = None
        if keys is not None and os.path.relpath(value, directory) not in keys:
            add(f"{path}: {value} is not a key of Secret {secret['secretName']}")

    # --- the properties of issue 7 ---
    refiner_routes = []
    for listener, chain, hcm in connection_managers(config):
        for vh in hcm["route_config"]["virtual_hosts"]:
            for route in vh["routes"]:
                if route.get("match", {}).get("prefix", "").startswith(f"/{refiner}/"):
                    refiner_routes.append((listener, chain, hcm, route))
    if not refiner_routes:
        return problems + [f"no route for /{refiner}/"]
    for listener, chain, hcm, route in refiner_routes:
        where = f"listener {listener['name']}"
        action = route.get("route", {})
        timeout = duration_s(action.get("timeout", f"{DEFAULT_ROUTE_TIMEOUT_S}s"))
        if timeout != 0:
            add(f"{where}: Refiner route timeout {timeout} s (default 15 s), want 0 (off)")
        if "idle_timeout" in action and duration_s(action["idle_timeout"]) < HOUR_S:
            add(f"{where}: Refiner route idle_timeout {action['idle_timeout']} below an hour")
        if "max_stream_duration" in action:
            add(f"{where}: Refiner route has a max_stream_duration")
        idle = duration_s(hcm.get("stream_idle_timeout", f"{DEFAULT_STREAM_IDLE_S}s"))
        if idle != 0 and idle < HOUR_S:
            add(f"{where}: stream_idle_timeout {idle} s (default 300 s) below an hour")
        if duration_s(hcm.get("request_timeout", "0s")) != 0:
            add(f"{where}: request_timeout {hcm['request_timeout']} would end long streams")
        common = hcm.get("common_http_protocol_options", {})
        if "idle_timeout" in common and 0 < duration_s(common["idle_timeout"]) < HOUR_S:
            add(f"{where}: connection idle_timeout {common['idle_timeout']} below an hour")
        if duration_s(common.get("max_stream_duration", "0s")) != 0:
            add(f"{where}: max_stream_duration {common['max_stream_duration']} ends streams")
        tls = chain.get("transport_socket", {}).get("typed_config", {})
        alpn = tls.get("common_tls_context", {}).get("alpn_protocols", [])
        codec = hcm.get("codec_type", "AUTO")
        if codec != "HTTP2" and not (codec == "AUTO" and "h2" in alpn):
            add(f"{where}: downstream codec {codec} is not HTTP/2")
        name = action.get("cluster")
        cluster = clusters.get(name)
        if cluster is None:
            continue
        where = f"cluster {name}"
        grpc_checks = [h["grpc_health_check"] for h in cluster.get("health_checks", [])
                       if "grpc_health_check" in h]
        if not grpc_checks:
            add(f"{where}: no gRPC (grpc.health.v1) health check")
        elif not any(g.get("service_name") == refiner for g in grpc_checks):
            add(f"{where}: the gRPC health check does not ask for {refiner}")
        options = cluster.get("typed_extension_protocol_options", {}).get(UPSTREAM_HTTP, {})
        explicit = options.get("explicit_http_config", {})
        if "http2_protocol_options" not in explicit and "http2_protocol_options" not in cluster:
            add(f"{where}: the upstream is not HTTP/2 "
                "(explicit_http_config.http2_protocol_options)")
        if cluster.get("lb_policy", "ROUND_ROBIN") not in PER_STREAM_LB:
            add(f"{where}: lb_policy {cluster.get('lb_policy')} does not balance each new stream")
        if cluster.get("type") != "STRICT_DNS":
            add(f"{where}: type {cluster.get('type')}, want STRICT_DNS (every pod of the "
                "headless Service)")
    return problems


def self_test(text, deployment, service, generated, refiner):
    """Each break must be reported; the unbroken config must pass."""
    base = yaml.load(text, Loader=UniqueKeyLoader)

    def listener(c, name):
        return next(l for l in c["static_resources"]["listeners"] if l["name"] == name)

    def hcm(c, name="grpc"):
        return listener(c, name)["filter_chains"][0]["filters"][0]["typed_config"]

    def route(c):
        return hcm(c)["route_config"]["virtual_hosts"][0]["routes"][0]

    def cluster(c):
        return c["static_resources"]["clusters"][0]

    def tls(c):
        return listener(c, "grpc")["filter_chains"][0]["transport_socket"]["typed_config"]

    breaks = {
        "misspelt field": lambda c: hcm(c).update(stream_idle_timout="3600s"),
        "unknown @type": lambda c: hcm(c).update({"@type": TYPE_PREFIX + "envoy.config.filter."
                                                  "network.http_connection_manager.v2."
                                                  "HttpConnectionManager"}),
        "duration 1h": lambda c: hcm(c).update(stream_idle_timeout="1h"),
        "port as a string": lambda c: listener(c, "grpc")["address"]["socket_address"].update(
            port_value="8443"),
        "enum typo": lambda c: cluster(c).update(lb_policy="LEAST_REQUESTS"),
        "route to a missing cluster": lambda c: route(c)["route"].update(cluster="mocap"),
        "load_assignment of another cluster": lambda c: cluster(c)["load_assignment"].update(
            cluster_name="other"),
        "router not last": lambda c: hcm(c, "ready")["http_filters"].reverse(),
        "route timeout default": lambda c: route(c)["route"].pop("timeout"),
        "route timeout 60s": lambda c: route(c)["route"].update(timeout="60s"),
        "route idle 300s": lambda c: route(c)["route"].update(idle_timeout="300s"),
        "stream idle default": lambda c: hcm(c).pop("stream_idle_timeout"),
        "connection idle 60s": lambda c: hcm(c)["common_http_protocol_options"].update(
            idle_timeout="60s"),
        "max_stream_duration": lambda c: hcm(c)["common_http_protocol_options"].update(
            max_stream_duration="1800s"),
        "downstream HTTP/1": lambda c: hcm(c).update(codec_type="HTTP1"),
        "no health check": lambda c: cluster(c).pop("health_checks"),
        "HTTP health check": lambda c: cluster(c)["health_checks"][0].update(
            http_health_check={"path": "/"}) or cluster(c)["health_checks"][0].pop(
            "grpc_health_check"),
        "health of another service": lambda c: cluster(c)["health_checks"][0][
            "grpc_health_check"].update(service_name="grpc.health.v1.Health"),
        "HTTP/1 upstream": lambda c: cluster(c).pop("typed_extension_protocol_options"),
        "hash balancing": lambda c: cluster(c).update(lb_policy="MAGLEV"),
        "LOGICAL_DNS": lambda c: cluster(c).update(type="LOGICAL_DNS"),
        "listener port not exposed": lambda c: listener(c, "grpc")["address"][
            "socket_address"].update(port_value=9443),
        "admin on every interface": lambda c: c["admin"]["address"]["socket_address"].update(
            address="0.0.0.0"),
        "file outside the mounts": lambda c: tls(c)["common_tls_context"]["tls_certificates"][
            0]["private_key"].update(filename="/etc/ssl/private/tls.key"),
        "file not in the Secret": lambda c: tls(c)["common_tls_context"]["tls_certificates"][
            0]["private_key"].update(filename="/etc/envoy/tls/server.key"),
        "no Refiner route": lambda c: route(c)["match"].update(prefix="/mocap.refine.v2.Refiner/"),
    }
    failures = []
    clean = check(base, deployment, service, generated, refiner)
    if clean:
        failures.append("the unbroken config fails: " + "; ".join(clean))
    for name, edit in breaks.items():
        config = copy.deepcopy(base)
        edit(config)
        if not check(config, deployment, service, generated, refiner):
            failures.append(f"break not reported: {name}")
    # A repeated key is a YAML-level break: PyYAML's safe_load keeps the last value silently.
    repeated = "stream_idle_timeout: 3600s\n                stream_idle_timeout: 60s"
    doubled = text.replace("stream_idle_timeout: 3600s", repeated, 1)
    try:
        yaml.load(doubled, Loader=UniqueKeyLoader)
        failures.append("break not reported: duplicate key")
    except yaml.YAMLError as error:
        if "duplicate key" not in str(error):
            failures.append(f"self test: the duplicate-key edit broke the YAML otherwise: {error}")
    if doubled == text:
        failures.append("self test: the duplicate-key edit found no stream_idle_timeout")
    # Other deployments: the Service aimed at the readiness port, the config key renamed.
    other = copy.deepcopy(service)
    other["spec"]["ports"][0]["targetPort"] = "ready"
    if not check(base, deployment, other, generated, refiner):
        failures.append("break not reported: Service targets the readiness listener")
    if not check(base, deployment, service, {}, refiner):
        failures.append("break not reported: config not generated into the ConfigMap")
    total = len(breaks) + 3
    return failures, total


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repo", default=os.path.join(os.path.dirname(__file__), "..", ".."))
    parser.add_argument("--self_test", action="store_true")
    args = parser.parse_args()
    path = os.path.join(args.repo, "deploy", "overlays", "prod", "envoy-config.yaml")
    text = open(path).read()
    try:
        config = yaml.load(text, Loader=UniqueKeyLoader)
    except yaml.YAMLError as error:
        print(f"{path}: {error}")
        return 1
    deployment, service, generated = load_deployment(args.repo)
    refiner = refiner_service(args.repo)
    problems = check(config, deployment, service, generated, refiner)
    for problem in problems:
        print(f"{path}: {problem}")
    if args.self_test:
        failures, total = self_test(text, deployment, service, generated, refiner)
        for failure in failures:
            print(f"self test: {failure}")
        print(f"self test: {total - len(failures)} of {total} breaks reported")
        problems += failures
    if not problems:
        print(f"{path}: schema, references and stream properties OK (service {refiner})")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
