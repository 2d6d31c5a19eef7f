#include "nanopress/dem/hdf5_io.hpp"

#include <hdf5.h>

#include <stdexcept>

namespace nanopress::dem::h5 {

namespace {
void check(herr_t status, const std::string& what) {
  if (status < 0) throw std::runtime_error("HDF5: " + what);
}
hid_t checked(hid_t id, const std::string& what) {
  if (id < 0) throw std::runtime_error("HDF5: " + what);
  return id;
}
struct Handle {  // short-lived dataspaces, datasets, types, attributes
  hid_t id;
  herr_t (*close)(hid_t);
  ~Handle() {
    if (id >= 0) close(id);
  }
};

template <class T>
void write_dataset(const Object& loc, const std::string& name, const std::vector<T>& v, std::size_t columns,
                   hid_t type) {
  const hsize_t dims[2] = {columns ? v.size() / columns : 0, columns};
  Handle space{checked(H5Screate_simple(columns > 1 ? 2 : 1, dims, nullptr), "dataspace " + name), H5Sclose};
  Handle set{checked(H5Dcreate2(loc.id(), name.c_str(), type, space.id, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                     "create dataset " + name),
             H5Dclose};
  if (!v.empty()) check(H5Dwrite(set.id, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "write " + name);
}

template <class T>
std::vector<T> read_dataset(const Object& loc, const std::string& name, hid_t type) {
  Handle set{checked(H5Dopen2(loc.id(), name.c_str(), H5P_DEFAULT), "missing dataset '" + name + "'"), H5Dclose};
  Handle space{H5Dget_space(set.id), H5Sclose};
  const hssize_t n = H5Sget_simple_extent_npoints(space.id);
  std::vector<T> v(static_cast<std::size_t>(n));
  if (n > 0) check(H5Dread(set.id, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "read " + name);
  return v;
}
}  // namespace

Object& Object::operator=(Object&& o) noexcept {
  std::swap(id_, o.id_);
  std::swap(kind_, o.kind_);
  return *this;
}

Object::~Object() {
  if (id_ < 0) return;
  if (kind_ == 1) H5Fclose(id_);
  else H5Gclose(id_);
}

Object create_file(const std::string& path) {
  return Object(checked(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "cannot create '" + path + "'"), 1);
}

Object open_file(const std::string& path) {
  H5E_BEGIN_TRY {
    const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (id >= 0) return Object(id, 1);
  }
  H5E_END_TRY;
  throw std::runtime_error("cannot open HDF5 file '" + path + "' (missing, unreadable or not HDF5)");
}

Object create_group(const Object& parent, const std::string& name) {
  return Object(checked(H5Gcreate2(parent.id(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "group " + name), 2);
}

Object open_group(const Object& parent, const std::string& name) {
  return Object(checked(H5Gopen2(parent.id(), name.c_str(), H5P_DEFAULT), "missing group '" + name + "'"), 2);
}

bool exists(const Object& parent, const std::string& name) { return H5Lexists(parent.id(), name.c_str(), H5P_DEFAULT) > 0; }

void write(const Object& loc, const std::string& name, const std::vector<double>& v, std::size_t columns,
           const std::string& unit) {
  write_dataset(loc, name, v, columns, H5T_NATIVE_DOUBLE);
  if (!unit.empty()) {
    Handle set{H5Dopen2(loc.id(), name.c_str(), H5P_DEFAULT), H5Dclose};
    Handle type{H5Tcopy(H5T_C_S1), H5Tclose};
    H5Tset_size(type.id, unit.size());
    Handle space{H5Screate(H5S_SCALAR), H5Sclose};
    Handle attr{checked(H5Acreate2(set.id, "unit", type.id, space.id, H5P_DEFAULT, H5P_DEFAULT), "unit"), H5Aclose};
    check(H5Awrite(attr.id, type.id, unit.data()), "unit");
  }
}
void write(const Object& loc, const std::string& name, const std::vector<std::int32_t>& v, std::size_t columns) {
  write_dataset(loc, name, v, columns, H5T_NATIVE_INT32);
}
void write(const Object& loc, const std::string& name, const std::vector<std::uint32_t>& v) {
  write_dataset(loc, name, v, 1, H5T_NATIVE_UINT32);
}
std::vector<double> read_doubles(const Object& loc, const std::string& name) {
  return read_dataset<double>(loc, name, H5T_NATIVE_DOUBLE);
}
std::vector<std::int32_t> read_ints(const Object& loc, const std::string& name) {
  return read_dataset<std::int32_t>(loc, name, H5T_NATIVE_INT32);
}
std::vector<std::uint32_t> read_uints(const Object& loc, const std::string& name) {
  return read_dataset<std::uint32_t>(loc, name, H5T_NATIVE_UINT32);
}

void attribute(const Object& loc, const std::string& name, double v) {
  Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  Handle attr{checked(H5Acreate2(loc.id(), name.c_str(), H5T_NATIVE_DOUBLE, space.id, H5P_DEFAULT, H5P_DEFAULT), "attribute " + name), H5Aclose};
  check(H5Awrite(attr.id, H5T_NATIVE_DOUBLE, &v), "attribute " + name);
}

void attribute(const Object& loc, const std::string& name, const std::string& v) {
  Handle type{H5Tcopy(H5T_C_S1), H5Tclose};
  H5Tset_size(type.id, std::max<std::size_t>(1, v.size()));
  Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  Handle attr{checked(H5Acreate2(loc.id(), name.c_str(), type.id, space.id, H5P_DEFAULT, H5P_DEFAULT), "attribute " + name), H5Aclose};
  std::string padded = v.empty() ? std::string(1, '\0') : v;
  check(H5Awrite(attr.id, type.id, padded.data()), "attribute " + name);
}

double read_attribute_double(const Object& loc, const std::string& name) {
  Handle attr{checked(H5Aopen(loc.id(), name.c_str(), H5P_DEFAULT), "missing attribute '" + name + "'"), H5Aclose};
  double v = 0;
  check(H5Aread(attr.id, H5T_NATIVE_DOUBLE, &v), "read attribute " + name);
  return v;
}

std::string read_attribute_string(const Object& loc, const std::string& name) {
  Handle attr{checked(H5Aopen(loc.id(), name.c_str(), H5P_DEFAULT), "missing attribute '" + name + "'"), H5Aclose};
  Handle type{H5Aget_type(attr.id), H5Tclose};
  const std::size_t size = H5Tget_size(type.id);
  std::string v(size, '\0');
  Handle mem{H5Tcopy(H5T_C_S1), H5Tclose};
  H5Tset_size(mem.id, size);
  check(H5Aread(attr.id, mem.id, v.data()), "read attribute " + name);
  while (!v.empty() && v.back() == '\0') v.pop_back();
  return v;
}

}  // namespace nanopress::dem::h5
