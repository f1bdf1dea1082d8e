# Synthetic label volumes and images with analytic ground truth.
add_library(cogmesh-synthlib STATIC synth.c synth_write.c)
target_include_directories(cogmesh-synthlib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(cogmesh-synthlib PRIVATE ${COG_WARNINGS})
target_link_libraries(cogmesh-synthlib PUBLIC cogmesh cogmesh-io m)

add_executable(cogmesh-synth synth_main.c)
target_compile_options(cogmesh-synth PRIVATE ${COG_WARNINGS})
target_link_libraries(cogmesh-synth PRIVATE cogmesh-synthlib)
