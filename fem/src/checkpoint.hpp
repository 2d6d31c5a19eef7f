#pragma once
// Checkpoints of the pressing solver (private to fem/): a flat binary archive for one rank's
// state, and the checkpoint folder with its write protocol. No deal.II here: the solver
// (solver.cc) says what goes into the archive.
#include <mpi.h>

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace nanopress::fem {

/// 64-bit FNV-1a of `data`, continuing from `h`: the scene identity of a checkpoint and the
/// check sum of each rank file. Not cryptographic; it guards against mistakes, not attacks.
std::uint64_t fnv1a(const std::string& data, std::uint64_t h = 14695981039346656037ull);

class Archive;
// Declared before Archive so that its operator& finds them for any element type.
void io(Archive& a, std::string& s);
template <class T>
void io(Archive& a, std::vector<T>& v);
template <class T, std::size_t N>
void io(Archive& a, std::array<T, N>& v);
template <class A, class B>
void io(Archive& a, std::pair<A, B>& p);

/// A flat binary archive with one function for both directions: `a & x` appends x when saving
/// and reads it back when loading, so that every list of fields is written once and save and
/// load cannot drift apart. Numbers are stored as their bytes: a checkpoint continues a run
/// bit for bit on the same kind of machine, it is not an exchange format. Other types provide
/// `void io(Archive&, T&)` (found by argument-dependent lookup).
class Archive {
 public:
  Archive() = default;                                        ///< saving
  explicit Archive(std::string data) : loading_(true), data_(std::move(data)) {}  ///< loading
  bool loading() const { return loading_; }
  const std::string& data() const { return data_; }
  /// Loading: bytes not read yet (a complete read leaves none).
  std::size_t remaining() const { return data_.size() - pos_; }

  template <class T>
  Archive& operator&(T& v) {
    if constexpr (std::is_arithmetic_v<T> || std::is_enum_v<T>) bytes(&v, sizeof v);
    else io(*this, v);
    return *this;
  }
  /// n raw bytes at p (saved, or filled from the archive); throws at the end of the data.
  void bytes(void* p, std::size_t n);

 private:
  bool loading_ = false;
  std::string data_;
  std::size_t pos_ = 0;
};

/// Loading a length: it cannot exceed the bytes left (each element takes at least one), so a
/// damaged file gives a clear error instead of a huge allocation.
std::uint64_t io_length(Archive& a, std::uint64_t n);

template <class T>
void io(Archive& a, std::vector<T>& v) {
  const std::uint64_t n = io_length(a, v.size());
  if (a.loading()) v.resize(n);
  for (auto& x : v) a & x;
}
template <class T, std::size_t N>
void io(Archive& a, std::array<T, N>& v) {
  for (auto& x : v) a & x;
}
template <class A, class B>
void io(Archive& a, std::pair<A, B>& p) {
  a & p.first & p.second;
}

/// The checkpoint folder of a scene, `<output directory>/<output name>.checkpoint/`:
///
///     step_00000040.w7.rank_0000.bin   one file per MPI rank: header + that rank's state
///                                      (step 40, the 7th checkpoint written in this folder)
///     metadata.txt                     written last, by rank 0: names the complete step
///
/// Writing (collective): every rank writes its file under a temporary name, flushes it to disk
/// and renames it; after a barrier rank 0 writes metadata.txt the same way; only then are the
/// files of older steps deleted. A kill at any moment therefore leaves metadata.txt naming a step
/// whose files are all complete: the previous checkpoint or the new one.
/// Every rank file carries the format version, the step, the number of ranks, the scene hash
/// (parameters and input files) and a check sum of its content, so a checkpoint of another
/// scene, of another number of ranks or a damaged file is refused with a message.
class CheckpointStore {
 public:
  /// 3 (session 33): a quadrature point's state carries 12 internal variables (the shear
  /// hardening's path memory last); 2 (session 17): 11 (shear hardening's offset and its applied
  /// part after the reverse-loading fabric), 9 before
  static constexpr std::uint32_t kVersion = 3;
  CheckpointStore(std::string folder, std::uint64_t scene_hash, MPI_Comm comm);
  const std::string& folder() const { return folder_; }
  /// The step that metadata.txt names, or -1 when there is no (readable) checkpoint. Collective.
  int latest_step() const;
  /// Writes this rank's `payload` as the checkpoint of `step`. Collective; throws on every rank
  /// when one of them could not write (the previous checkpoint then stays in place).
  void write(int step, const std::string& payload) const;
  /// This rank's payload of the checkpoint that metadata.txt names, and its step. Collective;
  /// throws on every rank, with the reason, when it cannot be used.
  std::string read(int& step) const;
  /// Deletes the folder (metadata.txt first, so a half-deleted folder is no checkpoint).
  /// Collective.
  void remove() const;

 private:
  static std::string file_prefix(int step, int serial);
  std::string rank_file(int step, int serial, int rank) const;
  std::string folder_;
  std::uint64_t scene_hash_;
  MPI_Comm comm_;
  int rank_ = 0, n_ranks_ = 1;
};

/// Throws on every rank of comm when `ok` is false on any of them, with the message of the
/// lowest failing rank: keeps the ranks together when an I/O error hits only some of them.
void throw_if_any_failed(bool ok, const std::string& message, MPI_Comm comm);

}  // namespace nanopress::fem
