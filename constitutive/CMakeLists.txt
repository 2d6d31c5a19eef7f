# The continuum material (paper sections 4-6): no deal.II, no DEM internals.
add_library(nanopress_constitutive
  src/model_file.cpp
  src/elasticity.cpp
  src/yield_surface.cpp
  src/material.cpp
  src/stress_tests.cpp
  src/point_driver.cpp
  src/curve_compare.cpp
  src/benchmark.cpp
  src/calibration_data.cpp
  src/calibration_formulas.cpp
  src/calibration.cpp
  src/calibration_reverse.cpp
  src/calibration_shear.cpp
  src/calibration_refine.cpp
  src/calibration_bootstrap.cpp
  src/calibration_output.cpp
  src/calibration_report.cpp
  src/calibration_validation.cpp
)
target_include_directories(nanopress_constitutive PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(nanopress_constitutive PUBLIC Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json ZLIB::ZLIB nanopress_common OpenMP::OpenMP_CXX)
# GCC 12 reports "may be used uninitialized" inside Eigen's AVX-512 intrinsics (a known false
# positive of -march=native builds); keep the warning for our own code everywhere else.
target_compile_options(nanopress_constitutive PUBLIC $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
