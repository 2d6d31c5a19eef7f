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
)
target_include_directories(nanopress_constitutive PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(nanopress_constitutive PUBLIC Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json)
