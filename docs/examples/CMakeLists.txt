# A capture station outside mocap-refine, built against the installed client:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/opt/mocap && cmake --build build
cmake_minimum_required(VERSION 3.25)
project(station LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(mocap_refine 0.1 CONFIG REQUIRED COMPONENTS core client)
add_executable(station station.cc)
target_link_libraries(station PRIVATE mocap::client mocap::core)
