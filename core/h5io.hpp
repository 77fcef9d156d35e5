// core/h5io.hpp — thin writer/reader for qsfv run files (README "File formats").
//
// A run file is an HDF5 file of groups ("/params", "/margins", …), attributes (strings,
// doubles, integers, integer and double arrays) and datasets of doubles — 1-D (N) or 2-D
// row-major (rows × cols, time first). This header is the only interface qsfv code needs; it
// includes no HDF5 header.
//
//     core::h5::Writer w("out/run.h5");            // builds the file in memory
//     w.attr("/", "format", "qsfv-run/2");
//     w.attr("/params", "l", 1.0);                    // creates /params
//     w.attr("/controller", "orders", std::vector<int>{2, 2});
//     w.dataset("/t", t);                             // std::vector<double>, 1-D
//     w.dataset("/x", N, n, x_rowmajor);              // 2-D from a contiguous buffer
//     w.dataset("/controller/K", K);                  // any Eigen matrix, 2-D
//     w.commit();                                     // writes out/run.h5 atomically
//
//     core::h5::Reader r("out/run.h5");
//     std::string format = r.attr_string("/", "format");
//     core::h5::Array x = r.dataset("/x");          // x.shape = {N, n}, x.data row-major
//
// Guarantees:
//   * Nothing half-written is left behind: the Writer builds the file in memory (HDF5 core
//     driver); `commit()` writes the image with core::write_file_atomic (unique temporary,
//     checked writes, rename over `path`). A Writer destroyed without a commit writes nothing;
//     a full disk gives core::IoError and no file.
//   * Attribute names and child links keep their creation order (HDF5 creation-order
//     tracking), so `attr_names` and `children` list them in the order they were written —
//     e.g. model parameters in the order the model documents them.
//   * Every failure throws `h5::Error` (a std::runtime_error) whose message names the file
//     and the object (and attribute), plus the innermost HDF5 error when there is one. HDF5's
//     automatic error printing is switched off (H5::Exception::dontPrint()).
//
// Storage types: doubles as IEEE 64-bit; integer scalars (any integral type, bool as 0/1) as
// signed 64-bit; integer arrays as signed 32-bit; strings as variable-length UTF-8. Readers
// such as h5py read all of these natively.
//
// Paths: absolute ("/margins/phi") or relative to the root ("margins/phi"); "" and "/" are
// the root group. Missing parent groups are created by the Writer.
//
// Threads: HDF5 state is process-wide; do not use Writers/Readers from several threads at
// once unless the HDF5 library was built thread-safe.
#pragma once

#include <Eigen/Core>

#include <concepts>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace core::h5 {

/// Any failure of the HDF5 layer; the message names the file and the object.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A dataset read back: its shape (outermost first; {} for a scalar dataset) and its values
/// flattened in row-major order.
struct Array {
  std::vector<std::size_t> shape;
  std::vector<double> data;

  std::size_t rank() const noexcept { return shape.size(); }
  /// shape[0] (1 for a scalar dataset).
  std::size_t rows() const noexcept { return shape.empty() ? 1 : shape[0]; }
  /// Product of shape[1..] (1 for rank ≤ 1).
  std::size_t cols() const noexcept;
};

/// Row-major dynamic matrix, the natural in-memory form of a 2-D dataset.
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

namespace detail {
struct WriterState;
struct ReaderState;
}  // namespace detail

/// Writes one HDF5 file via a temporary name; see the file comment for the guarantees.
/// Non-copyable, movable. Writing an attribute or dataset that already exists replaces it.
class Writer {
 public:
  /// Starts a file image in memory; nothing touches the disk before commit(). The directory
  /// must exist. @throws Error naming `path` if it does not.
  explicit Writer(std::string path);
  /// Without a successful commit(): closes and removes the temporary file (never throws).
  ~Writer();
  Writer(Writer&&) noexcept;
  Writer& operator=(Writer&&) noexcept;
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// The final path, and the name of the in-memory image (never a file on disk).
  const std::string& path() const noexcept;
  std::string temp_path() const;
  bool committed() const noexcept;

  // --- Attributes on `object`: a group path (created with its parents if missing) or an
  //     existing dataset. ---------------------------------------------------------------------

  /// String attribute (variable-length UTF-8).
  void attr(std::string_view object, std::string_view name, std::string_view value);
  /// Double attribute (float promotes to it).
  void attr(std::string_view object, std::string_view name, double value);
  /// Integer attribute, stored as int64 — any integral type, bool as 0/1 (the NAME_pass
  /// convention of /checks).
  template <std::integral I>
  void attr(std::string_view object, std::string_view name, I value) {
    attr_integer(object, name, static_cast<std::int64_t>(value));
  }
  /// 1-D double-array attribute (e.g. poles); pass a std::vector or std::array.
  void attr(std::string_view object, std::string_view name, std::span<const double> values);
  /// 1-D int-array attribute (e.g. orders), stored as int32.
  void attr(std::string_view object, std::string_view name, std::span<const int> values);

  // --- Datasets of doubles; parent groups are created as needed. ----------------------------

  /// 1-D dataset of shape (values.size()).
  void dataset(std::string_view path, std::span<const double> values);
  /// 2-D dataset of shape (rows, cols) from a row-major buffer of rows·cols values
  /// (std::invalid_argument otherwise).
  void dataset(std::string_view path, std::size_t rows, std::size_t cols,
               std::span<const double> row_major);
  /// Any Eigen matrix expression as a 2-D dataset of shape (rows(), cols()), whatever its
  /// storage order; a compile-time vector (Eigen::VectorXd, RowVector3d, …) becomes 1-D.
  template <typename Derived>
  void dataset(std::string_view path, const Eigen::DenseBase<Derived>& m) {
    if constexpr (Derived::IsVectorAtCompileTime) {
      const Eigen::VectorXd v = m.derived().template cast<double>();
      dataset(path, std::span<const double>(v.data(), static_cast<std::size_t>(v.size())));
    } else {
      const RowMatrix a = m.derived().template cast<double>();
      dataset(path, static_cast<std::size_t>(a.rows()), static_cast<std::size_t>(a.cols()),
              std::span<const double>(a.data(), static_cast<std::size_t>(a.size())));
    }
  }

  /// Serializes the image and writes it to path() with core::write_file_atomic (unique
  /// temporary, checked writes, rename), replacing any file there. Afterwards every write
  /// throws. @throws Error if HDF5 fails, core::IoError if the disk write fails (nothing is
  /// left on disk then).
  void commit();
  /// The finished file's bytes instead of writing them (e.g. to stage them with
  /// core::OutputDir::stage); afterwards every write throws. @throws Error if HDF5 fails.
  std::string image();

 private:
  void attr_integer(std::string_view object, std::string_view name, std::int64_t value);
  std::unique_ptr<detail::WriterState> impl_;
};

/// Reads an HDF5 file (read-only). Non-copyable, movable.
class Reader {
 public:
  /// @throws Error naming `path` if it does not exist or is not an HDF5 file.
  explicit Reader(std::string path);
  ~Reader();
  Reader(Reader&&) noexcept;
  Reader& operator=(Reader&&) noexcept;
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  const std::string& path() const noexcept;

  /// Whether a group or dataset exists at `object`.
  bool exists(std::string_view object) const;
  bool is_group(std::string_view object) const;
  bool is_dataset(std::string_view object) const;
  bool has_attr(std::string_view object, std::string_view name) const;

  /// Attribute names of a group or dataset, in creation order (name order for files written
  /// without creation-order tracking).
  std::vector<std::string> attr_names(std::string_view object) const;
  /// Names (not paths) of the groups and datasets directly in `group`, in creation order.
  std::vector<std::string> children(std::string_view group) const;

  // Attributes. Each throws Error naming file, object and attribute when it is missing or of
  // another kind (e.g. attr_double on a string).
  std::string attr_string(std::string_view object, std::string_view name) const;
  /// A floating or integer scalar, as double.
  double attr_double(std::string_view object, std::string_view name) const;
  /// An integer scalar.
  std::int64_t attr_int(std::string_view object, std::string_view name) const;
  /// A floating or integer array (a scalar reads as one value).
  std::vector<double> attr_doubles(std::string_view object, std::string_view name) const;
  /// An integer array (a scalar reads as one value).
  std::vector<int> attr_ints(std::string_view object, std::string_view name) const;

  // Datasets of numbers (any floating or integer type, read as double).
  /// Shape, outermost first ({} for a scalar dataset).
  std::vector<std::size_t> shape(std::string_view dataset) const;
  /// Shape and row-major data. A dataset that declares more than `max_values` values is refused
  /// (Error naming it and its shape) before anything is allocated: a small crafted file can
  /// declare 2^40 values.
  Array dataset(std::string_view path, std::size_t max_values = kMaxDatasetValues) const;
  static constexpr std::size_t kMaxDatasetValues = std::size_t{1} << 26;  ///< 512 MiB of doubles
  /// A 1-D (as N × 1) or 2-D dataset as a matrix; Error for higher rank.
  RowMatrix matrix(std::string_view path) const;

 private:
  std::unique_ptr<detail::ReaderState> impl_;
};

}  // namespace core::h5
