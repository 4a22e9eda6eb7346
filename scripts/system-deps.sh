#!/usr/bin/env bash
# Install the Debian packages named on the command line that are missing, and say which.
# Used by `make test` (and so by CI): a fresh machine has nothing, and a test that needs a
# system package (chromium for the browser test of report.html, Mesa's EGL or OSMesa for the
# offscreen render of an exported MJCF file) must not fail for want of it.
set -euo pipefail
missing=()
for pkg in "$@"; do
    if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
        missing+=("$pkg")
    fi
done
if [ ${#missing[@]} -eq 0 ]; then
    echo "system packages: $* already installed"
    exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
    echo "system packages missing: ${missing[*]}; this is not a Debian/Ubuntu machine:" \
        "install them with your package manager" >&2
    exit 1
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    SUDO="sudo"
fi
echo "system packages: installing ${missing[*]} (apt-get)"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
echo "system packages: installed ${missing[*]}"
