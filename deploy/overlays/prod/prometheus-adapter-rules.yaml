# Rule for the Prometheus adapter (kubernetes-sigs/prometheus-adapter): exposes the gauge
# mocap_active_sessions of each pod as the custom metric the HPA reads. Merge it into the
# adapter's own config (its "rules:" list) where the adapter is installed; this ConfigMap
# keeps the rule next to the HPA that needs it.
apiVersion: v1
kind: ConfigMap
metadata:
  name: mocap-refine-prometheus-adapter-rules
data:
  rules.yaml: |
    rules:
      - seriesQuery: 'mocap_active_sessions{namespace!="",pod!=""}'
        resources:
          overrides:
            namespace: {resource: "namespace"}
            pod: {resource: "pod"}
        name:
          matches: "^mocap_active_sessions$"
          as: "mocap_active_sessions"
        metricsQuery: 'max(<<.Series>>{<<.LabelMatchers>>}) by (<<.GroupBy>>)'
