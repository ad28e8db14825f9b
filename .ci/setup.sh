#!/usr/bin/env bash
# Installs what building and testing need, only where it is missing (idempotent).
# Usage: .ci/setup.sh [build|test]   build = wasm toolchain; test = build + Chromium + npm packages.
set -euo pipefail
cd "$(dirname "$0")/.."
what="${1:-test}"

fail() { echo "setup: $*" >&2; exit 1; }
step() { echo "setup: $*" >&2; }

command -v cargo >/dev/null || fail "cargo not found: install Rust with rustup (https://rustup.rs) first"
command -v rustup >/dev/null || fail "rustup not found: the wasm32 target is installed through rustup"

# The wasm-bindgen CLI must match the crate version pinned in Cargo.lock exactly, or wasm-pack
# silently installs its own copy at every build.
bindgen_version=$(awk '/^name = "wasm-bindgen"$/ {getline; gsub(/version = |"/, ""); print; exit}' Cargo.lock)
[ -n "$bindgen_version" ] || fail "cannot read the wasm-bindgen version from Cargo.lock"
wasm_pack_version=0.15.1

if ! rustup target list --installed | grep -qx wasm32-unknown-unknown; then
  step "adding the wasm32-unknown-unknown target"
  rustup target add wasm32-unknown-unknown || fail "rustup target add wasm32-unknown-unknown failed"
fi

if ! wasm-pack --version 2>/dev/null | grep -q "$wasm_pack_version"; then
  step "installing wasm-pack $wasm_pack_version (a few minutes, once)"
  cargo install wasm-pack --version "$wasm_pack_version" --locked || fail "cargo install wasm-pack failed"
fi

if ! wasm-bindgen --version 2>/dev/null | grep -q "$bindgen_version"; then
  step "installing wasm-bindgen-cli $bindgen_version (a few minutes, once)"
  # Not --locked: one of the CLI's locked dependencies is no longer on the registry.
  cargo install wasm-bindgen-cli --version "$bindgen_version" --no-default-features --force \
    || fail "cargo install wasm-bindgen-cli $bindgen_version failed"
fi

# Debian's binaryen (wasm-opt 108) breaks the module at load; wasm-pack would pick it up from PATH.
if command -v wasm-opt >/dev/null && wasm-opt --version 2>/dev/null | grep -q 'version 108'; then
  fail "wasm-opt 108 (Debian binaryen) is on PATH and breaks the wasm module; remove it (apt-get remove binaryen)"
fi

[ "$what" = build ] && exit 0

if [ ! -x /usr/bin/chromium ]; then
  step "installing Debian chromium (for the browser tests)"
  sudo_cmd=""
  [ "$(id -u)" = 0 ] || sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq || fail "apt-get update failed"
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq chromium >/dev/null || fail "apt-get install chromium failed"
fi

command -v node >/dev/null || fail "node not found: install Node.js 20"
if [ ! -d www-tests/node_modules/playwright-core ]; then
  step "installing the npm packages of www-tests"
  (cd www-tests && npm ci --no-audit --no-fund) || fail "npm ci in www-tests failed"
fi
