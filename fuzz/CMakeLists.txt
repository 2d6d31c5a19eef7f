# libFuzzer targets (NANOPRESS_FUZZ=ON, clang only): scripts/fuzz.sh builds and runs them.
# Each target compiles the sources it exercises itself, instrumented for coverage, with
# AddressSanitizer and UndefinedBehaviorSanitizer; no HDF5, MPI or deal.II.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "NANOPRESS_FUZZ=ON needs clang (libFuzzer): configure with "
                      "-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ (scripts/fuzz.sh does)")
endif()

set(NANOPRESS_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g)

# paper.json's coefficients for fuzz_return_mapping, embedded so the binary runs anywhere
file(READ ${PROJECT_SOURCE_DIR}/data/models/paper.json NANOPRESS_PAPER_JSON)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/generated/paper_model_json.hpp.in
     "#pragma once\n// generated from data/models/paper.json by fuzz/CMakeLists.txt\n"
     "namespace nanopress_fuzz {\ninline constexpr const char* paper_model_json = R\"NPJSON(@NANOPRESS_PAPER_JSON@)NPJSON\";\n}\n")
configure_file(${CMAKE_CURRENT_BINARY_DIR}/generated/paper_model_json.hpp.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/paper_model_json.hpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/data/models/paper.json)

function(nanopress_fuzzer name)
  add_executable(${name} ${ARGN})
  target_compile_options(${name} PRIVATE ${NANOPRESS_FUZZ_FLAGS})
  target_link_options(${name} PRIVATE ${NANOPRESS_FUZZ_FLAGS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/generated)
  set_property(GLOBAL APPEND PROPERTY NANOPRESS_FUZZ_TARGETS ${name})
endfunction()

set(DEM ${PROJECT_SOURCE_DIR}/dem)
set(MAT ${PROJECT_SOURCE_DIR}/constitutive)
set(MATERIAL_SOURCES ${MAT}/src/model_file.cpp ${MAT}/src/elasticity.cpp ${MAT}/src/yield_surface.cpp
    ${MAT}/src/material.cpp)

nanopress_fuzzer(fuzz_parameter_file fuzz_parameter_file.cpp ${DEM}/src/parameter_file.cpp)
target_include_directories(fuzz_parameter_file PRIVATE ${DEM}/include)

nanopress_fuzzer(fuzz_campaign_file fuzz_campaign_file.cpp ${DEM}/src/parameter_file.cpp ${DEM}/src/campaign.cpp
                 ${DEM}/src/process.cpp)
target_include_directories(fuzz_campaign_file PRIVATE ${DEM}/include)
target_link_libraries(fuzz_campaign_file PRIVATE Eigen3::Eigen)

foreach(t fuzz_model_file fuzz_return_mapping)
  nanopress_fuzzer(${t} ${t}.cpp ${MATERIAL_SOURCES})
  target_include_directories(${t} PRIVATE ${MAT}/include ${PROJECT_SOURCE_DIR}/common/include)
  target_link_libraries(${t} PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json)
endforeach()

nanopress_fuzzer(fuzz_input_file fuzz_input_file.cpp ${PROJECT_SOURCE_DIR}/cli/input_file.cpp)
target_include_directories(fuzz_input_file PRIVATE ${PROJECT_SOURCE_DIR}/cli)
target_link_libraries(fuzz_input_file PRIVATE CLI11::CLI11)

get_property(_targets GLOBAL PROPERTY NANOPRESS_FUZZ_TARGETS)
add_custom_target(fuzz_all DEPENDS ${_targets})
