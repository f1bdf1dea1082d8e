# Benchmarks (never tests): build/bench/cogmesh-bench SUBCOMMAND ...
# Each bench_<name>.c provides int bench_<name>(int argc, char **argv).
file(GLOB COG_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.c)
add_executable(cogmesh-bench cogmesh_bench.c ${COG_BENCH_SOURCES})
set_target_properties(cogmesh-bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
target_include_directories(cogmesh-bench PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_compile_options(cogmesh-bench PRIVATE ${COG_WARNINGS})
target_link_libraries(cogmesh-bench PRIVATE cogmesh-synthlib cogmesh-io cogmesh m)

# Peers, built only when found; benchmark-only, never part of the product.
find_package(CGAL QUIET)
if(CGAL_FOUND)
  add_executable(cgal-delaunay cgal_delaunay.cpp)
  set_target_properties(cgal-delaunay PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  target_link_libraries(cgal-delaunay PRIVATE CGAL::CGAL)
endif()
