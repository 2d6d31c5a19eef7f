add_executable(test_dem
  test_main.cpp
  test_contact_laws.cpp
  test_pairs.cpp
  test_geometry.cpp
  test_process.cpp
  test_structure.cpp
  test_compaction.cpp
)
target_link_libraries(test_dem PRIVATE nanopress_dem Catch2::Catch2)
include(Catch)
catch_discover_tests(test_dem)
