# Placeholders so that every overlay renders; replace the contents out of band
# (kubectl create secret ... --dry-run=client -o yaml | kubectl apply -f -, or an external
# secrets operator). All are mounted optional: a plaintext overlay ignores them.
apiVersion: v1
kind: Secret
metadata:
  name: mocap-refine-tls
  annotations:
    mocap-refine/placeholder: "replace: server certificate chain, key and the client CA"
type: kubernetes.io/tls
data:
  tls.crt: ""
  tls.key: ""
  ca.crt: ""
---
apiVersion: v1
kind: Secret
metadata:
  name: mocap-refine-tokens
  annotations:
    mocap-refine/placeholder: "replace: one bearer token per line"
type: Opaque
data:
  tokens: ""
---
apiVersion: v1
kind: Secret
metadata:
  name: mocap-refine-checkpoint-key
  annotations:
    mocap-refine/placeholder: "replace: the checkpoint HMAC key, the same for every replica"
type: Opaque
data:
  key: ""
