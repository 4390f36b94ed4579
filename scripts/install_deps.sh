#!/usr/bin/env bash
# Installs the Debian 12 packages pcl_wgicp builds with (skips what is present).
set -euo pipefail
# pkg-config + libcairo2-dev: the pictures (Cairo, found through pkg-config); fonts-dejavu-core:
# their text; dpkg-dev + file: dpkg-shlibdeps and the binary check CPack uses for the .deb;
# clang-format-14: the format check; ccache: faster rebuilds (used when present).
packages=(build-essential cmake pkg-config dpkg-dev file libpcl-dev libeigen3-dev libflann-dev
          libnanoflann-dev libtbb-dev libceres-dev libcairo2-dev fonts-dejavu-core libgtest-dev libbenchmark-dev
          clang-format-14 ccache)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
