# CMocka tests: every tests/test_<module>.c is one executable and one CTest
# test. Helpers shared by tests live in tests/testlib_*.c.
find_path(CMOCKA_INCLUDE_DIR cmocka.h REQUIRED)
find_library(CMOCKA_LIBRARY cmocka REQUIRED)

file(GLOB COG_TESTLIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/testlib_*.c
  ${CMAKE_CURRENT_SOURCE_DIR}/testlib_*.cpp)
add_library(cogmesh-testlib STATIC ${COG_TESTLIB_SOURCES})
target_include_directories(cogmesh-testlib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  ${CMOCKA_INCLUDE_DIR} ${CMAKE_SOURCE_DIR}/src)
target_compile_options(cogmesh-testlib PRIVATE $<$<COMPILE_LANGUAGE:C>:${COG_WARNINGS}>
  $<$<COMPILE_LANGUAGE:CXX>:${COG_CXX_WARNINGS}>)
target_link_libraries(cogmesh-testlib PUBLIC cogmesh-synthlib cogmesh-io cogmesh ZLIB::ZLIB
  TIFF::TIFF ${CMOCKA_LIBRARY} m PRIVATE ${VTK_LIBRARIES})

file(GLOB COG_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
foreach(src ${COG_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_compile_options(${name} PRIVATE ${COG_WARNINGS})
  target_link_libraries(${name} PRIVATE cogmesh-testlib)
  add_test(NAME ${name} COMMAND ${name})
  # Tests find the executables and a scratch folder through the environment,
  # and the plugins, which are not in build/tests/ beside them, too.
  set_tests_properties(${name} PROPERTIES ENVIRONMENT
    "COG_BIN=${CMAKE_BINARY_DIR};COG_SCRATCH=${CMAKE_BINARY_DIR}/scratch/${name};COGMESH_PLUGIN_DIR=${CMAKE_BINARY_DIR}")
endforeach()

# Shell-level tests of the executables (CLI behaviour on good and bad input).
file(GLOB COG_SHELL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli_*.sh)
foreach(src ${COG_SHELL_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_test(NAME ${name} COMMAND bash ${src})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT
    "COG_BIN=${CMAKE_BINARY_DIR};COG_SCRATCH=${CMAKE_BINARY_DIR}/scratch/${name};COG_CMAKE=${CMAKE_COMMAND}")
endforeach()
