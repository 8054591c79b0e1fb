# Test suites mirror the source tree: tests/core/<folder> tests core/<folder>.
find_package(GTest REQUIRED)
include(GoogleTest)

add_subdirectory(testing)

set(service_test_dirs)
if(MOCAP_BUILD_SERVICE)
  set(service_test_dirs proto server client)
  set(python_test_dirs python)
elseif(MOCAP_BUILD_SERVER_BASE)
  set(service_test_dirs server)  # server_base_test only
endif()
file(GLOB test_dirs LIST_DIRECTORIES true RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}"
  core/* install deploy ${service_test_dirs} ${python_test_dirs})
list(SORT test_dirs)
foreach(dir ${test_dirs})
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt")
    add_subdirectory(${dir})
  endif()
endforeach()
