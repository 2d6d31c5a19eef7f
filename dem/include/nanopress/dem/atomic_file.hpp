#pragma once
// Write-then-rename: a reader never sees a half-written result, a killed writer leaves only
// a temporary file that the next run overwrites.
#include <cstdio>
#include <stdexcept>
#include <string>
#include <unistd.h>

namespace nanopress::dem {

class AtomicFile {
 public:
  explicit AtomicFile(std::string path)
      : path_(std::move(path)), temporary_(path_ + ".tmp" + std::to_string(::getpid())) {}
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  ~AtomicFile() {
    if (!committed_) std::remove(temporary_.c_str());
  }
  const std::string& temporary_path() const { return temporary_; }
  void commit() {
    if (std::rename(temporary_.c_str(), path_.c_str()) != 0)
      throw std::runtime_error("cannot rename '" + temporary_ + "' to '" + path_ + "'");
    committed_ = true;
  }

 private:
  std::string path_, temporary_;
  bool committed_ = false;
};

}  // namespace nanopress::dem
