add_library(nanopress_dem
  src/aggregation.cpp
  src/benchmark.cpp
  src/campaign.cpp
  src/compaction.cpp
  src/curve.cpp
  src/curve_average.cpp
  src/curve_table.cpp
  src/force_field.cpp
  src/hdf5_io.cpp
  src/material.cpp
  src/neighbor_list.cpp
  src/parameter_file.cpp
  src/process.cpp
  src/relaxation.cpp
  src/run_file.cpp
  src/structure_analysis.cpp
)
target_include_directories(nanopress_dem PUBLIC include)
target_link_libraries(nanopress_dem
  PUBLIC OpenMP::OpenMP_CXX Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::HDF5MPI ZLIB::ZLIB nanopress_common)
# The pair kernel's pre-pass (distances, attraction, law (4)) vectorises only when sqrt need not
# set errno; results are unchanged (errno is never read, the arguments are never negative).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/force_field.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno")
endif()
