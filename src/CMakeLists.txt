# libcogmesh: the core. libc and libm only; never reads or writes files.
# Every .c file in this folder belongs to the library.
file(GLOB COG_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(cogmesh STATIC ${COG_CORE_SOURCES})
target_include_directories(cogmesh PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(cogmesh PRIVATE ${COG_WARNINGS})
target_link_libraries(cogmesh PUBLIC m)
