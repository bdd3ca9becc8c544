#!/usr/bin/env bash
# Render every kustomize overlay in deploy/ and validate it strictly against Kubernetes 1.30.
# Renderer: `kubectl kustomize` (kubectl from Debian's kubernetes-client is installed when
# missing and run as root); validator: kubernetes-validate from the dev lock.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v kubectl >/dev/null; then
  if [ "$(id -u)" = 0 ]; then
    echo ">> installing kubectl (Debian kubernetes-client)"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends kubernetes-client >/dev/null
  else
    echo "kubectl not found: apt-get install kubernetes-client"; exit 1
  fi
fi
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for overlay in deploy/overlays/*/; do
  name=$(basename "$overlay")
  kubectl kustomize "$overlay" > "$out/$name.yaml"
  echo ">> rendered $name: $(grep -c '^kind:' "$out/$name.yaml") objects ($(grep '^kind:' "$out/$name.yaml" | awk '{print $2}' | sort | tr '\n' ' '))"
done
.venv/bin/kubernetes-validate --strict -k 1.30.0 --quiet "$out"/*.yaml
echo ">> every overlay valid (kubernetes-validate --strict -k 1.30)"
