add_executable(nanopress main.cpp dem_run.cpp dem_campaign.cpp bench.cpp input_file.cpp point.cpp bench_material.cpp calibrate.cpp)
target_include_directories(nanopress PRIVATE ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(nanopress PRIVATE nanopress_dem nanopress_constitutive CLI11::CLI11 MPI::MPI_CXX)
