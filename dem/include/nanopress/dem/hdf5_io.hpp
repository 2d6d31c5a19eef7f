#pragma once
// Minimal RAII layer over the HDF5 C API (the OpenMPI build of HDF5 ships no C++ API).
#include <cstdint>
#include <string>
#include <vector>

namespace nanopress::dem::h5 {

class Object {
 public:
  Object() = default;
  explicit Object(std::int64_t id, int kind) : id_(id), kind_(kind) {}
  Object(Object&& o) noexcept : id_(o.id_), kind_(o.kind_) { o.id_ = -1; }
  Object& operator=(Object&& o) noexcept;
  Object(const Object&) = delete;
  Object& operator=(const Object&) = delete;
  ~Object();
  std::int64_t id() const { return id_; }

 private:
  std::int64_t id_ = -1;
  int kind_ = 0;  // 1 file, 2 group
};

Object create_file(const std::string& path);  ///< truncates
Object open_file(const std::string& path);    ///< read only; throws naming the file
Object create_group(const Object& parent, const std::string& name);
Object open_group(const Object& parent, const std::string& name);
bool exists(const Object& parent, const std::string& name);

void write(const Object& loc, const std::string& name, const std::vector<double>& v, std::size_t columns = 1,
           const std::string& unit = "");
void write(const Object& loc, const std::string& name, const std::vector<std::int32_t>& v, std::size_t columns = 1);
void write(const Object& loc, const std::string& name, const std::vector<std::uint32_t>& v);
std::vector<double> read_doubles(const Object& loc, const std::string& name);
std::vector<std::int32_t> read_ints(const Object& loc, const std::string& name);
std::vector<std::uint32_t> read_uints(const Object& loc, const std::string& name);

void attribute(const Object& loc, const std::string& name, double v);
void attribute(const Object& loc, const std::string& name, const std::string& v);
double read_attribute_double(const Object& loc, const std::string& name);
std::string read_attribute_string(const Object& loc, const std::string& name);

}  // namespace nanopress::dem::h5
