# Header-only utilities below every module (no dependencies).
add_library(nanopress_common INTERFACE)
target_include_directories(nanopress_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
