# Envoy v1.28 bootstrap for mocap-refine (static). Downstream: TLS, HTTP/2, no route timeout
# and a one-hour stream idle timeout (a capture session is one stream that may last hours;
# Envoy's defaults, 15 s route timeout and 5 min stream idle, would cut it). Upstream: the
# headless Service's pod IPs (STRICT_DNS), TLS to the server, gRPC health checks,
# least-request balancing of each new stream, outlier ejection.
admin:
  address:
    socket_address: {address: 127.0.0.1, port_value: 9901}
static_resources:
  listeners:
    - name: ready
      address:
        socket_address: {address: 0.0.0.0, port_value: 8081}
      filter_chains:
        - filters:
            - name: envoy.filters.network.http_connection_manager
              typed_config:
                "@type": type.googleapis.com/envoy.extensions.filters.network.http_connection_manager.v3.HttpConnectionManager
                stat_prefix: ready
                route_config:
                  virtual_hosts:
                    - name: ready
                      domains: ["*"]
                      routes:
                        - match: {path: /ready}
                          direct_response: {status: 200, body: {inline_string: "ready\n"}}
                http_filters:
                  - name: envoy.filters.http.health_check
                    typed_config:
                      "@type": type.googleapis.com/envoy.extensions.filters.http.health_check.v3.HealthCheck
                      pass_through_mode: false
                      headers:
                        - name: ":path"
                          string_match: {exact: /ready}
                      cluster_min_healthy_percentages:
                        mocap_refine: {value: 1}
                  - name: envoy.filters.http.router
                    typed_config:
                      "@type": type.googleapis.com/envoy.extensions.filters.http.router.v3.Router
    - name: grpc
      address:
        socket_address: {address: 0.0.0.0, port_value: 8443}
      filter_chains:
        - transport_socket:
            name: envoy.transport_sockets.tls
            typed_config:
              "@type": type.googleapis.com/envoy.extensions.transport_sockets.tls.v3.DownstreamTlsContext
              common_tls_context:
                alpn_protocols: ["h2"]
                tls_certificates:
                  - certificate_chain: {filename: /etc/envoy/tls/tls.crt}
                    private_key: {filename: /etc/envoy/tls/tls.key}
          filters:
            - name: envoy.filters.network.http_connection_manager
              typed_config:
                "@type": type.googleapis.com/envoy.extensions.filters.network.http_connection_manager.v3.HttpConnectionManager
                stat_prefix: mocap_refine
                codec_type: HTTP2
                # Hour-long streams: a station may pause between takes with its stream open.
                stream_idle_timeout: 3600s
                request_timeout: 0s
                common_http_protocol_options:
                  idle_timeout: 3600s
                http2_protocol_options:
                  max_concurrent_streams: 1024
                  initial_stream_window_size: 1048576
                  initial_connection_window_size: 4194304
                  connection_keepalive: {interval: 30s, timeout: 10s}
                route_config:
                  name: mocap_refine
                  virtual_hosts:
                    - name: mocap_refine
                      domains: ["*"]
                      routes:
                        - match: {prefix: /mocap.refine.v1.Refiner/}
                          route:
                            cluster: mocap_refine
                            # 0 = no route timeout: a Refine stream lasts as long as the capture.
                            timeout: 0s
                            idle_timeout: 3600s
                        - match: {prefix: /grpc.health.v1.Health/}
                          route: {cluster: mocap_refine, timeout: 5s}
                        - match: {prefix: /grpc.reflection.}
                          route: {cluster: mocap_refine, timeout: 30s}
                http_filters:
                  - name: envoy.filters.http.router
                    typed_config:
                      "@type": type.googleapis.com/envoy.extensions.filters.http.router.v3.Router
  clusters:
    - name: mocap_refine
      type: STRICT_DNS
      dns_lookup_family: V4_ONLY
      dns_refresh_rate: 5s
      respect_dns_ttl: false
      connect_timeout: 2s
      # Each new stream goes to the pod with the fewest active streams (balancing at connect);
      # an open stream stays on its pod until it ends or the pod drains.
      lb_policy: LEAST_REQUEST
      typed_extension_protocol_options:
        envoy.extensions.upstreams.http.v3.HttpProtocolOptions:
          "@type": type.googleapis.com/envoy.extensions.upstreams.http.v3.HttpProtocolOptions
          explicit_http_config:
            http2_protocol_options:
              max_concurrent_streams: 1024
              connection_keepalive: {interval: 30s, timeout: 10s}
      # The default limit of 1024 concurrent requests per cluster would cap open sessions.
      circuit_breakers:
        thresholds:
          - priority: DEFAULT
            max_connections: 100000
            max_pending_requests: 100000
            max_requests: 100000
            max_retries: 3
      health_checks:
        - timeout: 2s
          interval: 5s
          unhealthy_threshold: 2
          healthy_threshold: 1
          no_traffic_interval: 5s
          grpc_health_check:
            service_name: mocap.refine.v1.Refiner
      outlier_detection:
        consecutive_5xx: 5
        base_ejection_time: 30s
        max_ejection_percent: 50
      transport_socket:
        name: envoy.transport_sockets.tls
        typed_config:
          "@type": type.googleapis.com/envoy.extensions.transport_sockets.tls.v3.UpstreamTlsContext
          sni: mocap-refine.mocap-refine.svc
          common_tls_context:
            alpn_protocols: ["h2"]
            validation_context:
              trusted_ca: {filename: /etc/envoy/tls/ca.crt}
              match_typed_subject_alt_names:
                - san_type: DNS
                  matcher: {exact: mocap-refine.mocap-refine.svc}
      load_assignment:
        cluster_name: mocap_refine
        endpoints:
          - lb_endpoints:
              - endpoint:
                  address:
                    socket_address:
                      address: mocap-refine.mocap-refine.svc.cluster.local
                      port_value: 50051
