#!/usr/bin/env bash
# Installs the Debian packages this project needs (build, tests, reports).
# Called by ./tests/run.sh and ./deploy/demo.sh. As root it runs apt-get;
# otherwise it prints the exact command to run and fails.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build ccache pkg-config
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  libeigen3-dev libspdlog-dev libfmt-dev catch2 libyaml-cpp-dev
  libzstd-dev liblz4-dev libssl-dev openssl
  python3 python3-matplotlib python3-numpy python3-distributed
  iproute2 procps iptables libnetfilter-queue-dev
  strace rt-tests
  libboost-dev nlohmann-json3-dev curl
  chromium
)

# quad-bridge: Boost.Beast and nlohmann-json; its page is tested in Chromium.
# The MCAP and bridge tests' independent clients run on Node.js: Debian's, unless the
# machine has a Node.js and npm of its own.
command -v npm >/dev/null 2>&1 || PACKAGES+=(nodejs npm)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "setup: installing missing Debian packages: ${missing[*]}"
if [ "$(id -u)" -ne 0 ]; then
  echo "setup: not root. Run:  sudo apt-get install -y ${missing[*]}" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
if ! apt-get install -y --no-install-recommends "${missing[@]}"; then
  apt-get update
  apt-get install -y --no-install-recommends "${missing[@]}"
fi
