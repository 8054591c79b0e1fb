#!/usr/bin/env bash
# check_station.sh BUILD_DIR STATION_SOURCE CXX
# Installs everything from BUILD_DIR into a scratch prefix, checks that the
# client, its generated headers, the .proto files and both binaries are there,
# builds the station of STATION_SOURCE (docs/examples) against the installed
# client with find_package(mocap_refine COMPONENTS core client) and no access
# to the source tree, and streams with it to two installed servers on
# 127.0.0.1, killing the first once results flow: the station must resume on
# the second and get every frame refined once.
set -euo pipefail
build_dir=$1
station_source=$2
cxx=$3
scratch=$(mktemp -d)
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill -KILL "$pid" 2>/dev/null || true; done
  rm -rf "$scratch"
}
trap cleanup EXIT
prefix=$scratch/prefix
cmake --install "$build_dir" --prefix "$prefix" >/dev/null
for file in lib/cmake/mocap_refine/mocap_refineConfig.cmake \
            lib/cmake/mocap_refine/mocap_clientTargets.cmake \
            lib/cmake/mocap_core/mocap_coreConfig.cmake \
            include/mocap/mocap/refine/v1/refiner.pb.h \
            include/mocap/mocap/refine/v1/refiner.grpc.pb.h \
            include/mocap/client/lib/resuming_session.h \
            include/mocap/proto/wire/frame_conversion.h \
            share/mocap_refine/proto/mocap/refine/v1/refiner.proto \
            bin/mocap-refine-server bin/mocap-refine; do
  test -e "$prefix/$file" || { echo "check_station: $file not installed" >&2; exit 1; }
done
"$prefix/bin/mocap-refine" --help >/dev/null

cmake -S "$station_source" -B "$scratch/build" -DCMAKE_CXX_COMPILER="$cxx" \
  -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release >"$scratch/configure.log" 2>&1 ||
  { cat "$scratch/configure.log" >&2; exit 1; }
cmake --build "$scratch/build" >"$scratch/build.log" 2>&1 || { cat "$scratch/build.log" >&2; exit 1; }

# Two servers on free ports; the port from each one's server_started line.
ports=()
for name in a b; do
  "$prefix/bin/mocap-refine-server" --listen=127.0.0.1:0 --workers=1 2>"$scratch/$name.log" &
  pids+=($!)
  port=""
  for _ in $(seq 1 100); do
    port=$(grep -o '"port":[0-9]*' "$scratch/$name.log" | head -1 | cut -d: -f2 || true)
    [ -n "$port" ] && break
    sleep 0.1
  done
  [ -n "$port" ] || { echo "check_station: server $name did not start" >&2; cat "$scratch/$name.log" >&2; exit 1; }
  ports+=("$port")
done

# 3 s of frames; server a dies (SIGKILL) after the first 30 results.
"$scratch/build/station" "127.0.0.1:${ports[0]},127.0.0.1:${ports[1]}" 3 >"$scratch/station.out" &
station=$!
for _ in $(seq 1 100); do
  grep -q '^frame 30' "$scratch/station.out" && break
  sleep 0.1
done
grep -q '^frame 30' "$scratch/station.out" || { echo "check_station: no results" >&2; exit 1; }
kill -KILL "${pids[0]}"
wait "$station" || { echo "check_station: station failed" >&2; cat "$scratch/station.out" >&2; exit 1; }
cat "$scratch/station.out"
# 3 s at 30 Hz = 90 frames, all refined once, on server b after one resume.
grep -q "^station: 90 frames sent, 90 refined, resumed 1 time(s), finished on 127.0.0.1:${ports[1]}$" \
  "$scratch/station.out"
