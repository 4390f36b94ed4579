#!/usr/bin/env bash
# Installs the Debian 12 packages pcl_wgicp builds with (skips what is present).
set -euo pipefail
# pkg-config + libcairo2-dev: the pictures (Cairo, found through pkg-config); fonts-dejavu-core:
# their text; dpkg-dev + file: dpkg-shlibdeps and the binary check CPack uses for the .deb;
# clang-format-14: the format check; ccache: faster rebuilds (used when present); ninja-build:
# faster builds (scripts/generator.sh); clang-14,
# libclang-rt-14-dev (the sanitizer and libFuzzer runtimes), libomp-14-dev (LLVM's OpenMP and
# its TSan annotations, libarcher) and llvm-14 (llvm-symbolizer): the sanitizer stage.
packages=(build-essential cmake ninja-build pkg-config dpkg-dev file libpcl-dev libeigen3-dev libflann-dev
          libnanoflann-dev libtbb-dev libceres-dev libcairo2-dev fonts-dejavu-core libgtest-dev libbenchmark-dev
          clang-format-14 ccache clang-14 libclang-rt-14-dev libomp-14-dev llvm-14)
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
