#!/usr/bin/env bash
# Builds the service, starts it on the embedded SQLite store, learns box.png and recognises it in
# box_in_scene.png (both from Debian's opencv-doc), writes an annotated picture, then keeps serving
# until Ctrl-C. With --exit it stops after the demo. Run as root on a fresh machine (it installs
# packages).
set -euo pipefail
cd "$(dirname "$0")/.."
keep_serving=1
[ "${1:-}" = "--exit" ] && keep_serving=0

scripts/build.sh release
bin=build/release/bin
data=/usr/share/doc/opencv-doc/examples/data
store="${RECOG_STORE:-recognition.db}"
port="${RECOG_PORT:-50051}"
mkdir -p out

echo "demo: starting recognition-server on 127.0.0.1:$port with store $store"
"$bin/recognition-server" --address "127.0.0.1:$port" --store "$store" &
server=$!
trap 'kill "$server" 2>/dev/null; wait "$server" 2>/dev/null' EXIT
export RECOG_SERVER="127.0.0.1:$port"
for _ in $(seq 50); do
  "$bin/recog" health > /dev/null 2>&1 && break
  sleep 0.2
done

if "$bin/recog" get --name demo-box > /dev/null 2>&1; then
  echo "demo: demo-box is already in the catalogue; learning a new version"
  id=$("$bin/recog" --json get --name demo-box | sed -n 's/.*"id": *"\([0-9]*\)".*/\1/p' | head -1)
  "$bin/recog" learn --name demo-box --width-m 0.12 --object-id "$id" "$data/box.png"
else
  "$bin/recog" learn --name demo-box --width-m 0.12 "$data/box.png"
fi
"$bin/recog" recognize --annotate out/box_in_scene.annotated.png "$data/box_in_scene.png"
echo "demo: annotated picture written to out/box_in_scene.annotated.png"
"$bin/recog" list

if [ "$keep_serving" = 1 ]; then
  echo "demo: the server keeps running on 127.0.0.1:$port (Ctrl-C stops it)"
  wait "$server"
fi
