# Synthetic label volumes and images with analytic ground truth: a library
# (every .c but the CLI's main) and the cogmesh-synth executable.
file(GLOB COG_SYNTH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
list(REMOVE_ITEM COG_SYNTH_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/synth_main.c)
add_library(cogmesh-synthlib STATIC ${COG_SYNTH_SOURCES})
target_include_directories(cogmesh-synthlib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(cogmesh-synthlib PRIVATE ${COG_WARNINGS})
target_link_libraries(cogmesh-synthlib PUBLIC cogmesh cogmesh-io m)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/synth_main.c)
  add_executable(cogmesh-synth synth_main.c)
  target_compile_options(cogmesh-synth PRIVATE ${COG_WARNINGS})
  target_link_libraries(cogmesh-synth PRIVATE cogmesh-synthlib)
endif()
