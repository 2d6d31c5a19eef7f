add_executable(nanopress main.cpp dem_run.cpp dem_campaign.cpp bench.cpp input_file.cpp point.cpp bench_material.cpp calibrate.cpp press.cpp
  pipeline.cpp pipeline_stage.cpp)
# the pipeline finds scripts/, examples/, data/ and meshes/ here when run outside the source tree
target_compile_definitions(nanopress PRIVATE NANOPRESS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_include_directories(nanopress PRIVATE ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(nanopress PRIVATE nanopress_common nanopress_dem nanopress_constitutive CLI11::CLI11 MPI::MPI_CXX)
target_link_libraries(nanopress PRIVATE nanopress_fem)   # links deal.II; its flags stay on fem (fem/CMakeLists.txt)
