// The checkpoint folder of a pressing scene: rank files, metadata, atomic replacement.
#include "checkpoint.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace nanopress::fem {

namespace fs = std::filesystem;

std::uint64_t fnv1a(const std::string& data, std::uint64_t h) {
  for (const unsigned char c : data) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

void Archive::bytes(void* p, std::size_t n) {
  if (!loading_) {
    data_.append(static_cast<const char*>(p), n);
    return;
  }
  if (n > remaining()) throw std::runtime_error("unexpected end of the data (truncated file)");
  std::memcpy(p, data_.data() + pos_, n);
  pos_ += n;
}

std::uint64_t io_length(Archive& a, std::uint64_t n) {
  a & n;
  if (a.loading() && n > a.remaining())
    throw std::runtime_error("a length of " + std::to_string(n) + " exceeds the data left");
  return n;
}

void io(Archive& a, std::string& s) {
  const std::uint64_t n = io_length(a, s.size());
  if (a.loading()) s.resize(n);
  if (n > 0) a.bytes(s.data(), n);
}

void throw_if_any_failed(bool ok, const std::string& message, MPI_Comm comm) {
  int bad = ok ? 0 : 1, any = 0;
  MPI_Allreduce(&bad, &any, 1, MPI_INT, MPI_MAX, comm);
  if (!any) return;
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  int who = ok ? INT_MAX : rank, lowest = 0;
  MPI_Allreduce(&who, &lowest, 1, MPI_INT, MPI_MIN, comm);
  std::string text = message;
  int n = int(text.size());
  MPI_Bcast(&n, 1, MPI_INT, lowest, comm);
  text.resize(std::size_t(n));
  MPI_Bcast(text.data(), n, MPI_CHAR, lowest, comm);
  throw std::runtime_error(text);
}

namespace {

constexpr const char* kMagic = "nanopress fem checkpoint";
constexpr const char* kMetadata = "metadata.txt";

/// Writes `data` to `path` atomically and durably: a temporary name in the same folder, flushed
/// to disk (fsync), then renamed over `path`. A reader sees the old file or the complete new one.
void write_synced(const std::string& path, const std::string& data) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) throw std::runtime_error("cannot write '" + tmp + "': " + std::strerror(errno));
  std::size_t done = 0;
  while (done < data.size()) {
    const ssize_t w = ::write(fd, data.data() + done, data.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      const std::string why = std::strerror(errno);
      ::close(fd);
      std::remove(tmp.c_str());
      throw std::runtime_error("error while writing '" + tmp + "': " + why);
    }
    done += std::size_t(w);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot flush '" + tmp + "' to disk: " + std::strerror(errno));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot rename '" + tmp + "' to '" + path + "': " + std::strerror(errno));
  }
}

/// Makes the renames in `folder` durable (a power cut after the rename keeps the new name).
void sync_folder(const std::string& folder) {
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read '" + path + "'");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string hex(std::uint64_t h) {
  std::ostringstream s;
  s << std::hex << std::setw(16) << std::setfill('0') << h;
  return s.str();
}

struct Metadata {
  std::uint32_t version = 0;
  int step = -1, serial = 0, ranks = 0;
  std::string scene;
};

/// metadata.txt: "key value" lines after the first line (kMagic). Throws when it is not one.
Metadata parse_metadata(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  if (line != kMagic) throw std::runtime_error("not a nanopress checkpoint");
  Metadata m;
  for (std::string key; in >> key;) {
    if (key == "version") in >> m.version;
    else if (key == "step") in >> m.step;
    else if (key == "write") in >> m.serial;
    else if (key == "ranks") in >> m.ranks;
    else if (key == "scene") in >> m.scene;
    else in.ignore(INT_MAX, '\n');  // later versions may add keys
  }
  if (in.bad() || m.version == 0 || m.step < 0 || m.serial < 1 || m.ranks < 1 || m.scene.empty())
    throw std::runtime_error("incomplete metadata");
  return m;
}

}  // namespace

CheckpointStore::CheckpointStore(std::string folder, std::uint64_t scene_hash, MPI_Comm comm)
    : folder_(std::move(folder)), scene_hash_(scene_hash), comm_(comm) {
  MPI_Comm_rank(comm, &rank_);
  MPI_Comm_size(comm, &n_ranks_);
}

std::string CheckpointStore::file_prefix(int step, int serial) {
  char name[64];
  std::snprintf(name, sizeof name, "step_%08d.w%d.", step, serial);
  return name;
}

std::string CheckpointStore::rank_file(int step, int serial, int rank) const {
  char name[32];
  std::snprintf(name, sizeof name, "rank_%04d.bin", rank);
  return folder_ + "/" + file_prefix(step, serial) + name;
}

int CheckpointStore::latest_step() const {
  int step = -1;
  if (rank_ == 0) try {
      step = parse_metadata(read_file(folder_ + "/" + kMetadata)).step;
    } catch (const std::exception&) {
      step = -1;
    }
  MPI_Bcast(&step, 1, MPI_INT, 0, comm_);
  return step;
}

void CheckpointStore::write(int step, const std::string& payload) const {
  bool ok = true;
  std::string message;
  // the write number: one more than that of the checkpoint in place (of whatever run), so that
  // no file is ever rewritten, not even when two checkpoints have the same step (the one written
  // when a run stops, after a resume that stops at the same increment)
  int serial = 1;
  try {
    if (rank_ == 0) {
      fs::create_directories(folder_);
      try {
        serial = parse_metadata(read_file(folder_ + "/" + kMetadata)).serial + 1;
      } catch (const std::exception&) {
        serial = 1;  // none (or damaged): it is replaced
      }
    }
  } catch (const std::exception& e) {
    ok = false;
    message = "cannot create the checkpoint folder '" + folder_ + "': " + e.what();
  }
  throw_if_any_failed(ok, message, comm_);  // also: the folder exists before anyone writes
  MPI_Bcast(&serial, 1, MPI_INT, 0, comm_);
  try {
    Archive file;
    std::string magic = kMagic, body = payload;
    std::uint32_t version = kVersion;
    std::uint64_t scene = scene_hash_, sum = fnv1a(payload);
    int s = step, w = serial, ranks = n_ranks_, rank = rank_;
    file & magic & version & s & w & ranks & rank & scene & sum & body;
    write_synced(rank_file(step, serial, rank_), file.data());
  } catch (const std::exception& e) {
    ok = false;
    message = std::string("checkpoint not written: ") + e.what();
  }
  throw_if_any_failed(ok, message, comm_);  // every rank file of `step` is complete
  if (rank_ == 0) try {
      std::ostringstream meta;
      meta << kMagic << "\nversion " << kVersion << "\nstep " << step << "\nwrite " << serial
           << "\nranks " << n_ranks_ << "\nscene " << hex(scene_hash_) << '\n';
      write_synced(folder_ + "/" + kMetadata, meta.str());
      sync_folder(folder_);
      // only now the older checkpoints (and temporary files of an interrupted write) can go
      const std::string prefix = file_prefix(step, serial);
      std::error_code ec;
      for (const auto& entry : fs::directory_iterator(folder_, ec)) {
        const std::string name = entry.path().filename().string();
        if (name.rfind("step_", 0) == 0 && name.rfind(prefix, 0) != 0) fs::remove(entry.path(), ec);
      }
    } catch (const std::exception& e) {
      ok = false;
      message = std::string("checkpoint metadata not written: ") + e.what();
    }
  throw_if_any_failed(ok, message, comm_);
}

std::string CheckpointStore::read(int& step) const {
  int serial = 0;
  bool ok = true;
  std::string message;
  const std::string where = "checkpoint '" + folder_ + "'";
  if (rank_ == 0) try {
      std::string text;
      try {
        text = read_file(folder_ + "/" + kMetadata);
      } catch (const std::exception&) {
        throw std::runtime_error("--resume: there is no checkpoint to resume: '" + folder_ + "/" +
                                 kMetadata + "' does not exist (run without --resume to start "
                                 "from the beginning)");
      }
      Metadata m;
      try {
        m = parse_metadata(text);
      } catch (const std::exception& e) {
        throw std::runtime_error(where + ": " + kMetadata + " is damaged (" + e.what() + ")");
      }
      if (m.version != kVersion)
        throw std::runtime_error(where + " has format version " + std::to_string(m.version) +
                                 ", this nanopress reads version " + std::to_string(kVersion));
      if (m.scene != hex(scene_hash_))
        throw std::runtime_error(where + " is of a different scene: its parameters or its model/mesh "
                                 "file differ from this run's. Resume with the scene it was written "
                                 "for, or run without --resume to start from the beginning");
      if (m.ranks != n_ranks_)
        throw std::runtime_error(where + " was written by " + std::to_string(m.ranks) +
                                 " MPI rank(s), this run has " + std::to_string(n_ranks_) +
                                 ": resuming requires the same number of ranks (mpirun -np " +
                                 std::to_string(m.ranks) + ")");
      step = m.step;
      serial = m.serial;
    } catch (const std::exception& e) {
      ok = false;
      message = e.what();
    }
  throw_if_any_failed(ok, message, comm_);
  MPI_Bcast(&step, 1, MPI_INT, 0, comm_);
  MPI_Bcast(&serial, 1, MPI_INT, 0, comm_);
  std::string payload;
  const std::string path = rank_file(step, serial, rank_);
  try {
    Archive file(read_file(path));
    std::string magic;
    std::uint32_t version = 0;
    std::uint64_t scene = 0, sum = 0;
    int s = -1, w = 0, ranks = 0, rank = -1;
    file & magic & version & s & w & ranks & rank & scene & sum & payload;
    if (magic != kMagic || version != kVersion || s != step || w != serial || ranks != n_ranks_ ||
        rank != rank_ || scene != scene_hash_)
      throw std::runtime_error("its header does not match metadata.txt");
    if (file.remaining() != 0 || fnv1a(payload) != sum) throw std::runtime_error("wrong check sum");
  } catch (const std::exception& e) {
    ok = false;
    message = where + ": file '" + path + "' is damaged (" + e.what() + ")";
  }
  throw_if_any_failed(ok, message, comm_);
  return payload;
}

void CheckpointStore::remove() const {
  if (rank_ == 0) {
    std::error_code ec;
    fs::remove(folder_ + "/" + kMetadata, ec);
    fs::remove_all(folder_, ec);
  }
  MPI_Barrier(comm_);
}

}  // namespace nanopress::fem
