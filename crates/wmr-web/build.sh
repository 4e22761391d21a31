#!/usr/bin/env bash
# Builds the playground (docs/playground.md): wmr-web for wasm32-unknown-unknown (profile
# `wasm`), then the page's files and the module into one folder (default target/playground),
# ready for any static file server.
#
#   crates/wmr-web/build.sh [OUT]
#   crates/wmr-web/build.sh --serve [PORT]   # build, then serve on http://127.0.0.1:PORT/ (8000)
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
serve=""
if [ "${1:-}" = "--serve" ]; then
  serve="${2:-8000}"
  out="target/playground"
else
  out="${1:-target/playground}"
fi
rustup target list --installed 2>/dev/null | grep -q '^wasm32-unknown-unknown$' || rustup target add wasm32-unknown-unknown
cargo build --profile wasm -p wmr-web --target wasm32-unknown-unknown
wasm="target/wasm32-unknown-unknown/wasm/wmr_web.wasm"
rm -rf "$out.tmp"
mkdir -p "$out.tmp"
cp crates/wmr-web/www/index.html crates/wmr-web/www/style.css crates/wmr-web/www/app.js crates/wmr-web/www/worker.js "$out.tmp/"
cp "$wasm" "$out.tmp/wmr_web.wasm"
# The service worker's cache is named after the build (the hash of every file it caches).
build="$(cat "$out.tmp"/* | sha256sum | cut -c1-16)"
sed "s/__BUILD__/$build/" crates/wmr-web/www/sw.js > "$out.tmp/sw.js"
# The folder lands whole: a server never sees half of a build.
rm -rf "$out"
mv "$out.tmp" "$out"
echo "playground built in $out ($(du -sh "$out" | cut -f1); build $build)"
if [ -n "$serve" ]; then
  echo "serving http://127.0.0.1:$serve/ (Ctrl-C stops)"
  exec python3 -m http.server --bind 127.0.0.1 --directory "$out" "$serve"
fi
