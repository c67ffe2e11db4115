#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Installs Glossy's build and test dependencies from Debian 12 packages. Idempotent: when every
# package is already installed it changes nothing and does not touch the network.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libeigen3-dev liboctomap-dev libccd-dev libfcl-dev
  cyclonedds-dev cyclonedds-tools
  libcivetweb-dev civetweb
  nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  clang libclang-rt-14-dev clang-format
  iproute2 util-linux
  # The status page and its tests: Chart.js (embedded into glossyd), Debian's Chromium for the
  # browser test, Python with a JSON-schema validator and the Prometheus text parser for the
  # API test.
  libjs-chart.js chromium python3 python3-jsonschema python3-prometheus-client
  # glossy eval's plots (Figs. 7, 9 and 10).
  gnuplot-nox
)
# Node.js and npm for the browser test's puppeteer-core (tests/web/package-lock.json): Debian's,
# unless the machine already has a node and npm of its own.
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  packages+=(nodejs npm)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

install_web_test_packages() {
  # puppeteer-core as pinned in the lockfile, installed again only when the lockfile changed.
  local dir stamp want
  dir="$(cd "$(dirname "$0")/.." && pwd)/tests/web"
  stamp="$dir/node_modules/.glossy-lock-sha256"
  want="$(sha256sum "$dir/package-lock.json" | cut -d' ' -f1)"
  if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    return 0
  fi
  echo "setup: npm ci in tests/web (puppeteer-core, no browser download)" >&2
  (cd "$dir" && PUPPETEER_SKIP_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error >&2)
  echo "$want" >"$stamp"
}

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages present" >&2
  install_web_test_packages
  exit 0
fi

echo "setup: installing ${missing[*]}" >&2
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then
    sudo_cmd=(sudo)
  else
    echo "setup: missing packages (${missing[*]}) and not root; run as root" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -q
"${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
install_web_test_packages
