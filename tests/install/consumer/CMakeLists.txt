# A program outside mocap-refine that uses only the installed mocap_core.
cmake_minimum_required(VERSION 3.25)
project(mocap_core_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(mocap_core 0.1 REQUIRED)
add_executable(consumer consumer.cc)
target_link_libraries(consumer PRIVATE mocap::core)
