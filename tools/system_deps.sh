#!/usr/bin/env bash
# System packages mpeg4fa uses (Debian names), installed by `make install` when missing and when it can
# (root with apt-get); otherwise it prints what to install and carries on.  `--test` adds the tools only the
# test suite uses (the Khronos glTF validator from npm).  MPEG4FA_NO_SYSTEM_DEPS=1 skips the whole step.
# Exit status: 0, or 1 when an install was attempted and failed (CI must not carry on with a broken setup).
set -uo pipefail
[ "${MPEG4FA_NO_SYSTEM_DEPS:-0}" = "1" ] && exit 0
cd "$(dirname "$0")/.."

need=()
have_lib() { ldconfig -p 2>/dev/null | grep -q "$1"; }
command -v espeak-ng >/dev/null 2>&1 || need+=(espeak-ng)                      # speech (say, demo)
have_lib libEGL_mesa || need+=(libegl1 libegl-mesa0 libgl1-mesa-dri)            # headless rendering
have_lib libOSMesa || need+=(libosmesa6)
command -v cc >/dev/null 2>&1 || need+=(gcc libc6-dev)                         # the decoder's batch kernel
command -v node >/dev/null 2>&1 || need+=(nodejs npm)                          # glTF validator, web player
command -v chromium >/dev/null 2>&1 || need+=(chromium)                        # web player tests
command -v chromedriver >/dev/null 2>&1 || need+=(chromium-driver)

status=0
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "mpeg4fa: installing system packages: ${need[*]}"
    export DEBIAN_FRONTEND=noninteractive
    { apt-get update -qq && apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null; } || {
      echo "mpeg4fa: error: apt-get could not install: ${need[*]}" >&2; status=1; }
  else
    echo "mpeg4fa: optional system packages missing (install them as root): apt-get install ${need[*]}"
  fi
fi

if [ "${1:-}" = "--test" ] && [ -f tools/gltf/package.json ] && [ ! -d tools/gltf/node_modules/gltf-validator ]; then
  if command -v npm >/dev/null 2>&1; then
    echo "mpeg4fa: installing the Khronos glTF validator (npm, tools/gltf)"
    (cd tools/gltf && npm install --silent --no-audit --no-fund) || {
      echo "mpeg4fa: error: npm could not install tools/gltf" >&2; status=1; }
  fi
fi
exit $status
