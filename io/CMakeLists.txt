# libcogmesh-io: readers and writers. C, plus thin extern "C" shims (*.cpp)
# around OpenImageIO and VTK. Every source in this folder belongs to it.
file(GLOB COG_IO_C_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
file(GLOB COG_IO_CXX_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(cogmesh-io STATIC ${COG_IO_C_SOURCES} ${COG_IO_CXX_SOURCES})
target_include_directories(cogmesh-io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(cogmesh-io PRIVATE
  $<$<COMPILE_LANGUAGE:C>:${COG_WARNINGS}>
  $<$<COMPILE_LANGUAGE:CXX>:${COG_CXX_WARNINGS}>)
# VTK and OIIO headers are not ours: include them as system headers.
target_link_libraries(cogmesh-io PUBLIC cogmesh PRIVATE TIFF::TIFF ZLIB::ZLIB
  PkgConfig::OIIO ${VTK_LIBRARIES} Threads::Threads)
