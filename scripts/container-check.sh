#!/usr/bin/env bash
# Build the Dockerfile with podman from a locally made Debian base and smoke-test it:
# /healthz, one /v1/curves call, one /v1/vectorize call, the HEALTHCHECK, and a clean stop. (../shared/DESIGN.md §5)
set -euo pipefail
cd "$(dirname "$0")/.."
WORK="${KCURVE_CI_WORK:-$PWD/.ci/work}"
mkdir -p "$WORK"
export CONTAINERS_CONF="$WORK/containers.conf" CONTAINERS_STORAGE_CONF="$WORK/storage.conf"
cat > "$CONTAINERS_CONF" <<CONF
[containers]
default_ulimits = ["nofile=4096:4096", "nproc=4096:4096"]
[engine]
runtime = "runc"
cgroup_manager = "cgroupfs"
events_logger = "file"
CONF
cat > "$CONTAINERS_STORAGE_CONF" <<CONF
[storage]
driver = "vfs"
runroot = "$WORK/run"
graphroot = "$WORK/storage"
CONF

need=()
for tool in podman runc debootstrap; do command -v "$tool" >/dev/null || need+=("$tool"); done
if [ ${#need[@]} -gt 0 ]; then
  echo ">> installing podman, buildah, runc, debootstrap"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq podman buildah runc debootstrap >/dev/null
fi

BASE=localhost/kcurve-bookworm-py
if ! podman image exists "$BASE"; then
  MIRROR=$(awk '/^URIs:/ {print $2; exit}' /etc/apt/sources.list.d/debian.sources 2>/dev/null || true)
  MIRROR=${MIRROR:-http://deb.debian.org/debian}
  echo ">> debootstrap bookworm base from $MIRROR (about 90 s)"
  rm -rf "$WORK/rootfs"
  debootstrap --variant=minbase --include=python3,python3-venv,ca-certificates bookworm "$WORK/rootfs" "$MIRROR" >"$WORK/debootstrap.log" 2>&1 \
    || { tail -20 "$WORK/debootstrap.log"; exit 1; }
  tar -C "$WORK/rootfs" -c . | podman import - "$BASE" >/dev/null
  rm -rf "$WORK/rootfs"
fi

echo ">> podman build"
podman build --format docker --network host \
  -v /etc/ssl/certs/ca-certificates.crt:/etc/ssl/certs/ca-certificates.crt:ro \
  --build-arg BASE="$BASE" -t localhost/kcurve:ci . 2>&1 | tail -5

NAME=kcurve-ci-$$
PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
cleanup() { podman rm -f "$NAME" >/dev/null 2>&1 || true; }
trap cleanup EXIT
echo ">> podman run on 127.0.0.1:$PORT, read-only root filesystem, /tmp a tmpfs (as deploy/ runs it)"
podman run -d --name "$NAME" --read-only --tmpfs /tmp:rw,size=64m -p "127.0.0.1:$PORT:8080" localhost/kcurve:ci >/dev/null

ok=""
started=$(date +%s)
for _ in $(seq 1 90); do
  if curl -fsS "http://127.0.0.1:$PORT/readyz" >/dev/null 2>&1; then ok=1; break; fi
  sleep 1
done
[ -n "$ok" ] || { echo "container never became ready"; podman logs "$NAME" | tail -30; exit 1; }
# every worker warms up from the kernels compiled into the image: seconds, not a compile
echo ">> /readyz: ready after $(( $(date +%s) - started )) s"
echo ">> /healthz: $(curl -fsS "http://127.0.0.1:$PORT/healthz")"
body=$(curl -fsS -X POST "http://127.0.0.1:$PORT/v1/curves" -H 'content-type: application/json' \
  -d '{"points": [[-1, 0], [0, 1], [1, 0], [2, 1]]}')
echo "$body" | python3 -c '
import json, sys
d = json.load(sys.stdin)
mid = d["segments"][0]["points"][1]
assert d["diagnostics"]["converged"], d["diagnostics"]["status"]
assert abs(mid[0] + 0.08187) < 1e-5 and abs(mid[1] - 1.71183) < 1e-5, mid
print(">> /v1/curves: converged, middle control point", mid)'
status=$(curl -s -o /dev/null -w '%{http_code}' -X POST "http://127.0.0.1:$PORT/v1/curves" -H 'content-type: application/json' -d '{"points": [[0, 0]]}')
[ "$status" = 422 ] || { echo "bad input answered $status, not 422"; exit 1; }
echo ">> bad input: 422"
curl -fsS "http://127.0.0.1:$PORT/" | grep -q '/static/app.js' || { echo "the playground page is not served"; exit 1; }
curl -fsS -o /dev/null "http://127.0.0.1:$PORT/static/app.js" || { echo "the playground script is not served"; exit 1; }
echo ">> playground page and assets served"
sample="${KCURVE_SHARED:-$(cd .. && pwd)/shared}/raster-samples/syn_star_filled.png"
if [ -f "$sample" ]; then
  body=$(curl -fsS -X POST "http://127.0.0.1:$PORT/v1/vectorize?detector=learned" -H 'content-type: image/png' \
    --data-binary @"$sample")
  echo "$body" | python3 -c '
import json, sys
d = json.load(sys.stdin)
corners = sum(p["kind"] == "corner" for path in d["paths"] for p in path["points"])
assert corners == 10, corners
print(">> /v1/vectorize (learned detector): star with", corners, "corner points,", d["segments"], "segments")'
else
  echo ">> /v1/vectorize skipped: $sample not found"
fi
user=$(podman inspect -f '{{.Config.User}}' "$NAME")
[ "$user" != "" ] && [ "$user" != "root" ] && [ "$user" != "0" ] || { echo "image runs as root"; exit 1; }
echo ">> runs as user $user"
healthy=""
for _ in $(seq 1 20); do
  if podman healthcheck run "$NAME" >/dev/null 2>&1; then healthy=1; break; fi
  sleep 1
done
[ -n "$healthy" ] || { echo "HEALTHCHECK did not pass"; exit 1; }
echo ">> HEALTHCHECK: healthy"
podman stop -t 20 "$NAME" >/dev/null
code=$(podman inspect -f '{{.State.ExitCode}}' "$NAME")
echo ">> stopped with SIGTERM, exit code $code"
[ "$code" = 0 ] || { echo "non-zero exit after SIGTERM"; podman logs "$NAME" | tail -20; exit 1; }
# a CPU limit (docker run --cpus, a Kubernetes limit) sets the default solve workers, not the host's CPU count
if podman run --rm --cpus 1 --entrypoint true localhost/kcurve:ci >/dev/null 2>&1; then
  quota=$(podman run --rm --cpus 1 --entrypoint python localhost/kcurve:ci -c \
    'from service.settings import Settings; from solver.cpus import usable_cpus; print(usable_cpus(), Settings().max_concurrency)' 2>/dev/null | tail -1)
  [ "$quota" = "1 1" ] || { echo "with --cpus 1: usable CPUs and solve workers '$quota', not '1 1'"; exit 1; }
  echo ">> with --cpus 1: 1 usable CPU, 1 solve worker (the host has $(nproc))"
else
  echo ">> CPU-limit check skipped: podman run --cpus 1 is not supported here"
fi
echo ">> container check passed"
