# Helpers shared by every folder: one call per library, one per test.

# Warnings every target of ours compiles with.
function(mocap_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  if(MOCAP_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# mocap_core_library(NAME SOURCES a.cc ... HEADERS a.h ... DEPS mocap::x ...)
#
# Builds core/NAME as the static library mocap_core_NAME with the alias
# mocap::NAME, exported in the mocap_core package. DEPS are PUBLIC: a core
# header may include the headers of the libraries it names.
function(mocap_core_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;HEADERS;DEPS" ${ARGN})
  set(target mocap_core_${name})
  add_library(${target} STATIC ${ARG_SOURCES} ${ARG_HEADERS})
  add_library(mocap::${name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<INSTALL_INTERFACE:include/mocap>)
  target_link_libraries(${target} PUBLIC ${ARG_DEPS})
  mocap_set_warnings(${target})
  install(TARGETS ${target} EXPORT mocap_coreTargets
    ARCHIVE DESTINATION lib)
  install(FILES ${ARG_HEADERS} DESTINATION include/mocap/core/${name})
  set_property(GLOBAL APPEND PROPERTY MOCAP_CORE_LIBRARIES ${target})
endfunction()

# mocap_test(NAME SOURCES a_test.cc ... DEPS mocap::x ... [LABELS l ...])
#
# One GoogleTest executable, registered with ctest test by test.
function(mocap_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} mocap::testing GTest::gmock_main)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/tests")
  mocap_set_warnings(${name})
  gtest_discover_tests(${name}
    WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
    PROPERTIES LABELS "${ARG_LABELS}"
    DISCOVERY_TIMEOUT 60)
endfunction()
