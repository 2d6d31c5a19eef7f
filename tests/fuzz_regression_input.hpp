#pragma once
// The bytes of a committed fuzz input under fuzz/regressions/ (shared by the test executables
// that replay them as unit tests).
#include <catch2/catch.hpp>
#include <fstream>
#include <sstream>
#include <string>

inline std::string regression_input(const std::string& name) {
  std::ifstream in(std::string(NANOPRESS_SOURCE_DIR) + "/fuzz/regressions/" + name, std::ios::binary);
  REQUIRE(in);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
