# libcogmesh-io: readers and writers, in C, with OpenImageIO and VTK behind
# two plugins loaded on first use (plugins.h): libcogmesh_oiio.so and
# libcogmesh_vtk.so, each a thin extern "C" shim (*.cpp) and an entry point.
# The library itself links neither. Every .c file of this folder belongs to
# the library except the plugins' own (listed here).
set(COG_OIIO_PLUGIN_SOURCES oiio_reader.cpp float_reader.cpp oiio_writer.cpp oiio_plugin.c plugin_host.c)
set(COG_VTK_PLUGIN_SOURCES vtk_reader.cpp vtk_writer.cpp vtk_legacy_writer.cpp vtk_plugin.c plugin_host.c)

file(GLOB COG_IO_C_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
list(REMOVE_ITEM COG_IO_C_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/oiio_plugin.c
  ${CMAKE_CURRENT_SOURCE_DIR}/vtk_plugin.c ${CMAKE_CURRENT_SOURCE_DIR}/plugin_host.c)
add_library(cogmesh-io STATIC ${COG_IO_C_SOURCES})
target_include_directories(cogmesh-io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(cogmesh-io PRIVATE ${COG_WARNINGS})
target_link_libraries(cogmesh-io PUBLIC cogmesh PRIVATE TIFF::TIFF ZLIB::ZLIB Threads::Threads
  ${CMAKE_DL_LIBS})

# Where the loader looks for the plugins besides $COGMESH_PLUGIN_DIR and the
# executable's own folder (the build tree): the install layout relative to
# the executable, then the configured prefix.
file(RELATIVE_PATH COG_PLUGIN_RELDIR ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR}/cogmesh)
set_property(SOURCE plugin_load.c APPEND PROPERTY COMPILE_DEFINITIONS
  COG_PLUGIN_RELDIR="${COG_PLUGIN_RELDIR}" COG_PLUGIN_INSTALL_DIR="${CMAKE_INSTALL_FULL_LIBDIR}/cogmesh")

# The plugins: dlopen-ed modules that export their entry point only and
# have no undefined symbol but their libraries' (-z defs). They land next
# to build/cogmesh.
function(cog_plugin target)
  add_library(${target} MODULE ${ARGN})
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/src)
  target_compile_options(${target} PRIVATE
    $<$<COMPILE_LANGUAGE:C>:${COG_WARNINGS}>
    $<$<COMPILE_LANGUAGE:CXX>:${COG_CXX_WARNINGS}>)
  set_target_properties(${target} PROPERTIES
    C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  # With clang's sanitizers the runtime lives in the executable only.
  if(NOT COG_FUZZ)
    target_link_options(${target} PRIVATE -Wl,-z,defs)
  endif()
  install(TARGETS ${target} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/cogmesh)
endfunction()

cog_plugin(cogmesh_oiio ${COG_OIIO_PLUGIN_SOURCES})
target_link_libraries(cogmesh_oiio PRIVATE PkgConfig::OIIO)
cog_plugin(cogmesh_vtk ${COG_VTK_PLUGIN_SOURCES})
# VTK and OIIO headers are not ours: the imported targets include them as
# system headers.
target_link_libraries(cogmesh_vtk PRIVATE ${VTK_LIBRARIES})
# Whatever links the library gets working plugins beside it.
add_dependencies(cogmesh-io cogmesh_oiio cogmesh_vtk)
