# The cogmesh executable.
file(GLOB COG_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
if(COG_CLI_SOURCES)
  add_executable(cogmesh-cli ${COG_CLI_SOURCES})
  set_target_properties(cogmesh-cli PROPERTIES OUTPUT_NAME cogmesh)
  target_compile_options(cogmesh-cli PRIVATE ${COG_WARNINGS})
  target_link_libraries(cogmesh-cli PRIVATE cogmesh-io cogmesh)
endif()

install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/cogmesh.1 DESTINATION share/man/man1)
if(TARGET cogmesh-cli)
  install(TARGETS cogmesh-cli RUNTIME DESTINATION bin)
endif()
