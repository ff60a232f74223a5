#!/usr/bin/env bash
# Install Debian's chromium for the viewer's real-browser tests (needs root + apt).
# Playwright drives this system browser; it never downloads a browser of its own.
set -u
if command -v chromium >/dev/null 2>&1 || [ -x /usr/bin/chromium ]; then
  exit 0
fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq >/dev/null 2>&1 || true
  apt-get install -y -qq chromium >/dev/null 2>&1 || echo "warning: could not install chromium" >&2
else
  echo "warning: chromium not found and cannot install it (need root + apt-get)" >&2
fi
exit 0
