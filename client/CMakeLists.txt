# client/: the mocap_client library a capture station links (lib/), the
# mocap-refine command-line tool (cli/), and a short station example.
foreach(dir lib cli examples)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt")
    add_subdirectory(${dir})
  endif()
endforeach()
