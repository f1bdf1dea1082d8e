# cogmesh: labelled images to region-tagged Delaunay meshes.
cmake_minimum_required(VERSION 3.18)
project(cogmesh VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_C_STANDARD 17)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(COG_WERROR "Treat warnings as errors" OFF)
option(COG_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(COG_BUILD_TESTS "Build the CMocka tests" ON)
option(COG_BUILD_BENCH "Build the benchmark programs" ON)
option(COG_FUZZ "Build the libFuzzer targets of tests/fuzz with AddressSanitizer and UndefinedBehaviorSanitizer (clang)" OFF)

# Predicates and everything that feeds them must not fuse multiply-adds:
# the exact fallback relies on every product being rounded on its own.
set(COG_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wstrict-prototypes
    -Wmissing-prototypes -Wvla -Wformat=2)
set(COG_CXX_WARNINGS -Wall -Wextra -Wpedantic)
add_compile_options(-ffp-contract=off -fno-fast-math)
# POSIX.1-2008 + XSI (strdup, glob, M_PI) on top of strict C17.
add_compile_definitions($<$<COMPILE_LANGUAGE:C>:_XOPEN_SOURCE=700>)
if(COG_WERROR)
  list(APPEND COG_WARNINGS -Werror)
  list(APPEND COG_CXX_WARNINGS -Werror)
endif()
if(COG_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

if(COG_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID STREQUAL "Clang" OR NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "COG_FUZZ needs clang and clang++ (CC=clang CXX=clang++), found ${CMAKE_C_COMPILER_ID}")
  endif()
  # Coverage for libFuzzer in every file, the plugins' too; the fuzz
  # targets themselves link libFuzzer (tests/fuzz).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -g)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)

find_package(PkgConfig REQUIRED)
find_package(TIFF REQUIRED)
find_package(ZLIB REQUIRED)
# OpenImageIO 2.4's CMake package is broken on Debian 12: use pkg-config.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
find_package(VTK REQUIRED COMPONENTS CommonCore CommonDataModel IOXML IOLegacy IOImage)
find_package(Threads REQUIRED)

# Every binary lands in the top of the build tree (build/cogmesh, ...);
# benchmarks go to build/bench/.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

add_subdirectory(src)
add_subdirectory(io)
add_subdirectory(data-synth)
add_subdirectory(src/cli)

if(COG_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(COG_BUILD_TESTS OR COG_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(COG_BUILD_BENCH)
  add_subdirectory(bench)
endif()
