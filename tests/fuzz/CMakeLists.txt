# Fuzz targets (fuzz_common.h): "name|source|definitions" ('+' between
# definitions). Each target is one source (fuzz_read.c once per format,
# with the extension it writes its input under) and is built
# two ways:
#  - COG_FUZZ=ON (clang): a libFuzzer executable build/fuzz/fuzz_NAME, run
#    by .ci/fuzz and bench/fuzz.sh;
#  - otherwise: the same target driven by fuzz_replay.c over the committed
#    seeds (corpus/NAME) and the inputs of past findings (regressions/NAME),
#    one CTest test each, so that no finding comes back in any build.
set(COG_FUZZ_TARGETS
  "read_tiff|fuzz_read.c|FUZZ_EXT=\".tif\""
  "read_nifti|fuzz_read.c|FUZZ_EXT=\".nii\"+FUZZ_GZ"
  "read_meta|fuzz_read.c|FUZZ_EXT=\".mha\""
  "read_nrrd|fuzz_read.c|FUZZ_EXT=\".nrrd\""
  "read_inr|fuzz_read.c|FUZZ_EXT=\".inr\"+FUZZ_GZ"
  "read_png|fuzz_read.c|FUZZ_EXT=\".png\""
  "read_jpeg|fuzz_read.c|FUZZ_EXT=\".jpg\""
  "read_slices|fuzz_slices.c|"
  "read_raw|fuzz_raw.c|"
  "palette|fuzz_palette.c|"
  "mesher|fuzz_mesher.c|"
  "mesh_io|fuzz_mesh_io.c|"
  "read_msh|fuzz_read_msh.c|")

add_library(cogmesh-fuzzlib STATIC fuzz_common.c ../testlib_mesh.c ../testlib_vtk.cpp)
target_include_directories(cogmesh-fuzzlib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/tests
  ${CMAKE_SOURCE_DIR}/src)
target_compile_options(cogmesh-fuzzlib PRIVATE $<$<COMPILE_LANGUAGE:C>:${COG_WARNINGS}>
  $<$<COMPILE_LANGUAGE:CXX>:${COG_CXX_WARNINGS}>)
target_link_libraries(cogmesh-fuzzlib PUBLIC cogmesh-io cogmesh ZLIB::ZLIB m PRIVATE ${VTK_LIBRARIES})

set(COG_FUZZ_NAMES "")
foreach(spec ${COG_FUZZ_TARGETS})
  string(REPLACE "|" ";" parts "${spec}")
  list(GET parts 0 name)
  list(GET parts 1 src)
  list(LENGTH parts nparts)
  set(defs "")
  if(nparts GREATER 2)
    list(GET parts 2 defs)
    string(REPLACE "+" ";" defs "${defs}")
  endif()
  list(APPEND COG_FUZZ_NAMES ${name})
  if(COG_FUZZ)
    add_executable(fuzz_${name} ${src})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_${name} ${src} fuzz_replay.c)
    add_test(NAME fuzz_${name} COMMAND fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
      ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    set_tests_properties(fuzz_${name} PROPERTIES ENVIRONMENT
      "COGMESH_PLUGIN_DIR=${CMAKE_BINARY_DIR};TMPDIR=${CMAKE_BINARY_DIR}/scratch"
      # OpenImageIO leaks an error string on some corrupt PNGs; full stacks
      # reach the suppression of .ci/lsan.supp (see run.sh).
      ENVIRONMENT_MODIFICATION "ASAN_OPTIONS=string_append::fast_unwind_on_malloc=0")
  endif()
  target_compile_definitions(fuzz_${name} PRIVATE ${defs})
  target_compile_options(fuzz_${name} PRIVATE ${COG_WARNINGS})
  target_link_libraries(fuzz_${name} PRIVATE cogmesh-fuzzlib)
  # The C++ runtime of the sanitizers (the plugins are C++).
  set_target_properties(fuzz_${name} PROPERTIES LINKER_LANGUAGE CXX
    RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
endforeach()
# The names, for the scripts that run the fuzzers.
file(WRITE ${CMAKE_BINARY_DIR}/fuzz/targets.txt "")
foreach(name ${COG_FUZZ_NAMES})
  file(APPEND ${CMAKE_BINARY_DIR}/fuzz/targets.txt "${name}\n")
endforeach()
# The seed generator (make_seeds.c), run by hand: its output is the corpus.
add_executable(fuzz_make_seeds make_seeds.c)
target_compile_options(fuzz_make_seeds PRIVATE ${COG_WARNINGS})
target_link_libraries(fuzz_make_seeds PRIVATE cogmesh-io cogmesh TIFF::TIFF)
set_target_properties(fuzz_make_seeds PROPERTIES LINKER_LANGUAGE CXX RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
