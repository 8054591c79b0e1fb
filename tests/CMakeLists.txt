# Test suites mirror the source tree: tests/core/<folder> tests core/<folder>.
find_package(GTest REQUIRED)
include(GoogleTest)

add_subdirectory(testing)

file(GLOB test_dirs LIST_DIRECTORIES true RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}"
  core/* proto server client install)
list(SORT test_dirs)
foreach(dir ${test_dirs})
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt")
    add_subdirectory(${dir})
  endif()
endforeach()
