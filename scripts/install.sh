#!/usr/bin/env bash
# Builds btr in release mode and installs it like a C library under PREFIX:
#   PREFIX/lib/libbtr.so.X.Y.Z (+ libbtr.so.X, libbtr.so links), PREFIX/lib/libbtr.a
#   PREFIX/include/btr.h, PREFIX/include/btr/btr.hpp
#   PREFIX/lib/pkgconfig/btr.pc, PREFIX/lib/cmake/btr/btrConfig{,Version}.cmake (btr::btr)
#   PREFIX/bin/btr
# Usage: scripts/install.sh PREFIX
set -euo pipefail
if [ $# -ne 1 ]; then
  echo "usage: $0 PREFIX" >&2
  exit 2
fi
root="$(cd "$(dirname "$0")/.." && pwd)"
mkdir -p "$1"
prefix="$(cd "$1" && pwd)"
version="$(sed -n 's/^version = "\(.*\)"/\1/p' "$root/Cargo.toml" | head -n 1)"
major="${version%%.*}"

(cd "$root" && cargo build --release --locked -p btr-capi -p btr-cli)
target="${CARGO_TARGET_DIR:-$root/target}/release"

install -d "$prefix/lib/pkgconfig" "$prefix/lib/cmake/btr" "$prefix/include/btr" "$prefix/bin"
# The C library is the crate btr-capi (capi/): libbtr_capi.{so,a}, whose SONAME is
# libbtr.so.MAJOR (capi/build.rs), installed under the names C programs link with.
install -m 755 "$target/libbtr_capi.so" "$prefix/lib/libbtr.so.$version"
ln -sf "libbtr.so.$version" "$prefix/lib/libbtr.so.$major"
ln -sf "libbtr.so.$major" "$prefix/lib/libbtr.so"
install -m 644 "$target/libbtr_capi.a" "$prefix/lib/libbtr.a"
install -m 644 "$root/include/btr.h" "$prefix/include/btr.h"
install -m 644 "$root/bindings/cpp/include/btr/btr.hpp" "$prefix/include/btr/btr.hpp"
install -m 755 "$target/btr" "$prefix/bin/btr"

# What a static link of the Rust runtime needs from the system.
static_libs="-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc"

cat > "$prefix/lib/pkgconfig/btr.pc" <<PC
prefix=$prefix
libdir=\${prefix}/lib
includedir=\${prefix}/include

Name: btr
Description: Bayesian Trajectory Replay: replay robot demonstrations with a Bayesian filter
Version: $version
Libs: -L\${libdir} -lbtr
Libs.private: $static_libs
Cflags: -I\${includedir}
PC

cat > "$prefix/lib/cmake/btr/btrConfig.cmake" <<CMAKE
# CMake package of btr: find_package(btr) gives the imported targets
#   btr::btr         the shared library libbtr.so (C header btr.h, C++ header btr/btr.hpp)
#   btr::btr_static  the static archive libbtr.a
get_filename_component(_btr_prefix "\${CMAKE_CURRENT_LIST_DIR}/../../.." ABSOLUTE)
if(NOT TARGET btr::btr)
  add_library(btr::btr SHARED IMPORTED)
  set_target_properties(btr::btr PROPERTIES
    IMPORTED_LOCATION "\${_btr_prefix}/lib/libbtr.so.$version"
    IMPORTED_SONAME "libbtr.so.$major"
    INTERFACE_INCLUDE_DIRECTORIES "\${_btr_prefix}/include")
endif()
if(NOT TARGET btr::btr_static)
  add_library(btr::btr_static STATIC IMPORTED)
  set_target_properties(btr::btr_static PROPERTIES
    IMPORTED_LOCATION "\${_btr_prefix}/lib/libbtr.a"
    INTERFACE_INCLUDE_DIRECTORIES "\${_btr_prefix}/include"
    INTERFACE_LINK_LIBRARIES "gcc_s;util;rt;pthread;m;dl")
endif()
set(btr_VERSION "$version")
set(btr_INCLUDE_DIRS "\${_btr_prefix}/include")
set(btr_LIBRARIES btr::btr)
unset(_btr_prefix)
CMAKE

cat > "$prefix/lib/cmake/btr/btrConfigVersion.cmake" <<CMAKE
# btr $version: compatible with requests for the same major version that are not newer
# than this one, also while 0.x: the C interface only grows within a major version and
# the SONAME (libbtr.so.$major) follows the major version alone.
set(PACKAGE_VERSION "$version")
set(PACKAGE_VERSION_COMPATIBLE FALSE)
if(NOT PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION
   AND PACKAGE_FIND_VERSION_MAJOR EQUAL "$major")
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
endif()
if(PACKAGE_FIND_VERSION STREQUAL PACKAGE_VERSION)
  set(PACKAGE_VERSION_EXACT TRUE)
endif()
CMAKE

echo "btr $version installed in $prefix"
