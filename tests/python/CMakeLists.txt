# python/mocap_refine against the real binaries: pytest (Debian's python3-pytest)
# over python/tests and the Python station of docs/examples, with the package
# from the checkout (PYTHONPATH=python), as a station developer would use it.
#   ctest --test-dir build -L python --output-on-failure
# Needs Debian's python3 with python3-grpcio, python3-grpc-tools, python3-pytest
# and python3-numpy (scripts/debian-packages.txt); /usr/bin/python3 first, since
# another python3 earlier on PATH rarely has Debian's grpcio.
find_program(MOCAP_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(MOCAP_PYTHON3 python3)
if(NOT MOCAP_PYTHON3)
  message(STATUS "python3 not found: python_package not registered")
  return()
endif()
add_test(NAME python_package
  COMMAND "${MOCAP_PYTHON3}" -m pytest -q -p no:cacheprovider "${PROJECT_SOURCE_DIR}/python/tests"
  WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
set_tests_properties(python_package PROPERTIES
  LABELS "python;service"
  TIMEOUT 600
  ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python;PYTHONDONTWRITEBYTECODE=1;MOCAP_SERVER_BINARY=$<TARGET_FILE:mocap-refine-server>;MOCAP_CLI_BINARY=$<TARGET_FILE:mocap-refine>")
