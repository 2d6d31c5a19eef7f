#pragma once
// Results are written to a temporary name in the same folder and renamed into place, so a
// reader never sees a half-written file, a killed writer leaves at most `<path>.tmp<pid>`, and
// a failed write is an error, not a short file. Header-only and below every module (dem/,
// constitutive/, fem/, cli/ all use it; dem/atomic_file.hpp is the same rule for files that a
// library such as HDF5 or zlib writes itself).
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>

namespace nanopress::common {

inline void write_file_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw std::runtime_error("cannot write '" + path + "'");
    out << text;
    out.flush();
    if (!out) {
      out.close();
      std::remove(tmp.c_str());
      throw std::runtime_error("error while writing '" + path + "'");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot rename '" + tmp + "' to '" + path + "'");
  }
}

}  // namespace nanopress::common
