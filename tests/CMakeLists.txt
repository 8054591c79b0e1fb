# Test suites mirror the source tree: tests/core/<folder> tests core/<folder>.
# Every folder is listed: a missing one fails the configure.
find_package(GTest REQUIRED)
include(GoogleTest)

add_subdirectory(testing)

foreach(folder ${MOCAP_CORE_FOLDERS})
  add_subdirectory(core/${folder})
endforeach()
add_subdirectory(install)
add_subdirectory(deploy)
if(MOCAP_BUILD_SERVICE)
  add_subdirectory(proto)
  add_subdirectory(server)
  add_subdirectory(client)
  add_subdirectory(python)
  if(MOCAP_BUILD_BENCHMARKS)
    add_subdirectory(bench)  # the echo server of bench/
  endif()
elseif(MOCAP_BUILD_SERVER_BASE)
  add_subdirectory(server)  # server_base_test only
endif()
