#!/usr/bin/env bash
# check_install.sh BUILD_DIR CONSUMER_SOURCE CXX
# Installs mocap_core from BUILD_DIR into a scratch prefix, builds the consumer
# against it (no access to the source tree) and runs it.
set -euo pipefail
build_dir=$1
consumer_source=$2
cxx=$3
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
cmake --install "$build_dir" --prefix "$scratch/prefix" --component Unspecified >/dev/null
test -f "$scratch/prefix/lib/cmake/mocap_core/mocap_coreConfig.cmake"
test -f "$scratch/prefix/include/mocap/core/skeleton/skeleton.h"
cmake -S "$consumer_source" -B "$scratch/build" -DCMAKE_CXX_COMPILER="$cxx" \
  -DCMAKE_PREFIX_PATH="$scratch/prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$scratch/build" >/dev/null
"$scratch/build/consumer"
