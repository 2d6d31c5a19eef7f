add_executable(test_dem
  test_main.cpp
)
target_link_libraries(test_dem PRIVATE nanopress_dem Catch2::Catch2)
include(Catch)
catch_discover_tests(test_dem)
