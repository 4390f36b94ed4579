#!/usr/bin/env bash
# Checks pcl_wgicp as users get it, from ./build (configured and built when missing):
#  1. `cmake --install` into a fresh prefix; every installed program runs `-h` with an empty
#     environment (no LD_LIBRARY_PATH: the programs carry RPATH $ORIGIN/../lib);
#  2. tests/install_consumer builds against the prefix with find_package(pcl_wgicp 0.2) and runs
#     without LD_LIBRARY_PATH; asking for version 1.0 must fail;
#  3. `pkg-config --cflags --libs pcl_wgicp` (PKG_CONFIG_PATH only) builds a small program that
#     finds the prefix's default model;
#  4. scripts/package.sh builds the .deb files; they are listed (dpkg-deb --info/--contents),
#     extracted with dpkg-deb -x into a temporary root (not installed), and the extracted
#     wgicp_simulate + wgicp_odometry run a short simulated sequence with the default model.
# Nothing is installed on the machine; everything goes to a temporary folder that is removed.
set -euo pipefail
cd "$(dirname "$0")/.."
unset LD_LIBRARY_PATH PCL_WGICP_MODEL_DIR
fail() { echo "check_install.sh: $*" >&2; exit 1; }
step() { echo "== $*"; }

source scripts/generator.sh
[ -f build/CMakeCache.txt ] || cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
programs=()
for f in examples/*.cpp; do programs+=("$(basename "$f" .cpp)"); done
cmake --build build -j"$(nproc)" --target pcl_wgicp "${programs[@]}"

work=$(mktemp -d "${TMPDIR:-/tmp}/pcl_wgicp_check.XXXXXX")
trap 'rm -rf "$work"' EXIT
prefix="$work/prefix"

step "install into $prefix"
cmake --install build --prefix "$prefix" > "$work/install.log"
[ -f "$prefix/share/pcl_wgicp/models/wgicp_default.wgnn" ] || fail "models not installed"
[ -f "$prefix/share/doc/pcl_wgicp/README.md" ] || fail "docs not installed"
for p in "${programs[@]}"; do
  exe="$prefix/bin/$p"
  [ -x "$exe" ] || fail "$p not installed"
  readelf -d "$exe" | grep -q 'R.*PATH.*\$ORIGIN/\.\./lib' || fail "$p has no \$ORIGIN RPATH"
  env -i "$exe" -h > "$work/$p.help" 2>&1 || { cat "$work/$p.help"; fail "$p -h failed"; }
  echo "$p -h: ok ($(head -1 "$work/$p.help" | cut -c1-60))"
done

step "find_package(pcl_wgicp 0.2) consumer"
cmake -S tests/install_consumer -B "$work/consumer" -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_PREFIX_PATH="$prefix" > "$work/consumer.log" || { cat "$work/consumer.log"; fail "consumer configure"; }
grep "pcl_wgicp 0.2" "$work/consumer.log"
cmake --build "$work/consumer" -j"$(nproc)" > "$work/consumer-build.log" ||
  { cat "$work/consumer-build.log"; fail "consumer build"; }
env -i "$work/consumer/consumer" || fail "consumer run without LD_LIBRARY_PATH"
if cmake -S tests/install_consumer -B "$work/consumer-too-new" -DPCL_WGICP_VERSION_WANTED=1.0 \
         -DCMAKE_PREFIX_PATH="$prefix" > "$work/too-new.log" 2>&1; then
  fail "find_package(pcl_wgicp 1.0) accepted version 0.2"
fi
echo "find_package(pcl_wgicp 1.0) refused: ok"

step "pkg-config"
export PKG_CONFIG_PATH="$prefix/lib/pkgconfig"
flags=$(pkg-config --cflags --libs pcl_wgicp) || fail "pkg-config pcl_wgicp"
echo "pkg-config --modversion: $(pkg-config --modversion pcl_wgicp)"
# shellcheck disable=SC2086
c++ -std=c++17 -O1 tests/install_consumer/pkgconfig_consumer.cpp -o "$work/pkgconfig_consumer" $flags \
    -Wl,-rpath,"$(pkg-config --variable=libdir pcl_wgicp)" || fail "build with pkg-config flags"
unset PKG_CONFIG_PATH
model=$(cd "$work" && env -i ./pkgconfig_consumer) || fail "pkg-config consumer run"
[ "$(realpath "$model")" = "$(realpath "$prefix/share/pcl_wgicp/models/wgicp_default.wgnn")" ] ||
  fail "default model found at $model, not in the prefix"
echo "pkg-config consumer: ok, default model $model"

step "Debian packages"
bash scripts/package.sh > "$work/package.log" || { cat "$work/package.log"; fail "package.sh"; }
deb=$(ls build/package/pcl-wgicp_*.deb)
dev=$(ls build/package/pcl-wgicp-dev_*.deb)
for d in "$deb" "$dev"; do
  echo "-- $d"
  dpkg-deb --field "$d" Package Version Depends
  dpkg-deb --contents "$d" | awk '{print "   " $6}' | grep -v '/$' | sed -n '1,40p'
done
dpkg-deb --field "$deb" Depends | grep -q 'libpcl-common1.13' || fail "no PCL dependency in $deb"
dpkg-deb --field "$deb" Depends | grep -q 'libgomp1' || fail "no libgomp1 dependency in $deb"
dpkg-deb --field "$deb" Depends | grep -q 'libgoogle-glog' || fail "no glog dependency (Ceres, linked statically) in $deb"
dpkg-deb --field "$dev" Depends | grep -q 'libeigen3-dev' || fail "no Eigen dependency in $dev"
# nanoflann is compiled into the library (src/core/kdtree.cpp): no installed header needs it.
! dpkg-deb --field "$dev" Depends | grep -q 'nanoflann' || fail "$dev depends on nanoflann"
root="$work/root"
dpkg-deb -x "$deb" "$root"
dpkg-deb -x "$dev" "$root"
bin="$root/usr/bin"
env -i "$bin/wgicp_simulate" -out "$work/sequence" -frames 6 -seed 3 > "$work/simulate.log" ||
  { cat "$work/simulate.log"; fail "extracted wgicp_simulate"; }
env -i "$bin/wgicp_odometry" "$work/sequence" -voxel 0.5 -model wgicp_default.wgnn -rejection 0.25 \
    -threads 2 -out "$work/odometry" > "$work/odometry.log" 2>&1 ||
  { cat "$work/odometry.log"; fail "extracted wgicp_odometry"; }
grep -E "^(method|wgicp_weighted)" "$work/odometry.log"
for f in wgicp_weighted_poses.txt wgicp_weighted_poses.tum wgicp_weighted_frames.csv trajectory.png; do
  [ -s "$work/odometry/$f" ] || fail "extracted wgicp_odometry wrote no $f"
done
echo "check_install.sh: all checks passed"
