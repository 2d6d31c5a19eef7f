cmake_minimum_required(VERSION 3.20)
project(nanopress VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(NANOPRESS_NATIVE "Optimise for the build machine's CPU (-march=native)" ON)
option(NANOPRESS_WERROR "Treat warnings as errors" OFF)
option(NANOPRESS_SANITIZE "Build every target with AddressSanitizer + UndefinedBehaviorSanitizer (scripts/ci_sanitize.sh)" OFF)
option(NANOPRESS_FUZZ "Build the libFuzzer targets in fuzz/ (clang only; scripts/fuzz.sh)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(NANOPRESS_WERROR)
  add_compile_options(-Werror)
endif()
if(NANOPRESS_NATIVE AND CMAKE_BUILD_TYPE STREQUAL "Release")
  add_compile_options(-march=native)
endif()
if(NANOPRESS_SANITIZE)
  # runtime behaviour (halt, leaks) is set by ASAN_OPTIONS / UBSAN_OPTIONS, see scripts/ci_sanitize.sh
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()
# No -ffast-math: the relaxation and the bond thresholds need IEEE semantics so that
# results do not depend on how the compiler reassociates sums.

find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(ZLIB REQUIRED)            # compressed campaign curves
find_package(MPI REQUIRED COMPONENTS CXX)  # DEM campaigns across ranks
find_package(PkgConfig REQUIRED)
# One HDF5 everywhere: the OpenMPI build that deal.II links (docs/architecture.md).
pkg_check_modules(HDF5MPI REQUIRED IMPORTED_TARGET hdf5-openmpi)

configure_file(cli/version.hpp.in ${CMAKE_BINARY_DIR}/generated/nanopress/version.hpp @ONLY)

add_subdirectory(common)  # header-only utilities below every module
add_subdirectory(dem)
add_subdirectory(constitutive)
add_subdirectory(fem)   # deal.II pressing solver; deal.II's setup applies to fem targets only
add_subdirectory(cli)
# benchmarks/material_instructions.py builds its own copy of this driver without -march=native;
# this one keeps it compiling and lets CTest bound its iterations
add_executable(material_cold_updates benchmarks/material_cold_updates.cpp)
target_link_libraries(material_cold_updates PRIVATE nanopress_constitutive)
if(NANOPRESS_FUZZ)
  add_subdirectory(fuzz)   # libFuzzer targets, clang only (fuzz/CMakeLists.txt)
endif()

include(CTest)
if(BUILD_TESTING)
  find_package(Catch2 2.13 REQUIRED)
  add_subdirectory(tests)
endif()
