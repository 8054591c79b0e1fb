# client/: the mocap_client library a capture station links (lib/), the load
# generator (loadtest/), the mocap-refine command-line tool (cli/), and a
# short station example. A missing folder fails the configure.
add_subdirectory(lib)
add_subdirectory(cli)
add_subdirectory(loadtest)
add_subdirectory(examples)
