// core/h5io.cpp — HDF5 C++ API (1.10) behind core/h5io.hpp.
//
// Every HDF5 call runs inside `guard`, which turns H5::Exception into h5::Error with the file,
// the action and object, the C++ API's message and the innermost entry of the HDF5 error stack
// (e.g. "errno = 2, error message = 'No such file or directory'"). Missing objects and
// attributes are detected before HDF5 is asked, so those messages are plain.
// Caveat: any HDF5 API call clears the error stack, including the H5Xclose a C++ destructor
// makes while the exception unwinds; objects whose failure reason matters (the file's property
// lists) are therefore kept alive outside the guarded lambda.
//
// The C API is used where the 1.10 C++ API has no wrapper: creation-order tracking
// (H5Pset_link_creation_order / H5Pset_attr_creation_order — there is no C++ group-creation
// property list), name-by-index lookups, file locking and the error-stack walk.
#include "core/h5io.hpp"

#include "core/files.hpp"

#include <H5Cpp.h>

#include <algorithm>
#include <filesystem>
#include <optional>
#include <system_error>
#include <utility>
#include <variant>

namespace core::h5 {

std::size_t Array::cols() const noexcept {
  std::size_t c = 1;
  for (std::size_t i = 1; i < shape.size(); ++i) c *= shape[i];
  return c;
}

namespace {

constexpr unsigned crt_order = H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED;

std::string quote(std::string_view s) {
  // Built with append (not "'" + s + "'"): GCC 12 -O3 issues a false -Wrestrict on the latter.
  std::string q;
  q.reserve(s.size() + 2);
  q.append(1, '\'').append(s).append(1, '\'');
  return q;
}

/// Non-empty components of a slash-separated path.
std::vector<std::string> split(std::string_view path) {
  std::vector<std::string> parts;
  std::size_t i = 0;
  while (i < path.size()) {
    const std::size_t j = std::min(path.find('/', i), path.size());
    if (j > i) parts.emplace_back(path.substr(i, j - i));
    i = j + 1;
  }
  return parts;
}

/// "/a/b" for "a/b", "/a//b/" …; "/" for the root.
std::string normalize(std::string_view path) {
  std::string out;
  for (const auto& p : split(path)) out += "/" + p;
  return out.empty() ? "/" : out;
}

/// Innermost description on the HDF5 error stack (then cleared), or "".
std::string innermost_hdf5_error() {
  std::string deepest;
  auto walk = [](unsigned /*n*/, const H5E_error2_t* e, void* data) -> herr_t {
    if (e->desc != nullptr && e->desc[0] != '\0') *static_cast<std::string*>(data) = e->desc;
    return 0;
  };
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, walk, &deepest);
  H5Eclear2(H5E_DEFAULT);
  return deepest;
}

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw Error("h5: " + quote(file) + ": " + what);
}

/// Runs f; converts H5::Exception to Error("h5: 'file': what: detail").
template <typename F>
auto guard(const std::string& file, const std::string& what, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const H5::Exception& e) {
    std::string detail = e.getDetailMsg();
    const std::string inner = innermost_hdf5_error();
    if (!inner.empty()) detail += ": " + inner;
    fail(file, what + ": " + detail);
  }
}

/// Checks a C API return value; throws H5::Exception so that guard() adds the context.
void c_check(herr_t status, const char* function) {
  if (status < 0) throw H5::Exception(function, "HDF5 C API call failed");
}

/// A raw property-list id, closed on scope exit.
struct PropList {
  hid_t id;
  explicit PropList(hid_t cls) : id(H5Pcreate(cls)) {
    if (id < 0) throw H5::Exception("H5Pcreate", "cannot create property list");
  }
  ~PropList() { H5Pclose(id); }
  PropList(const PropList&) = delete;
  PropList& operator=(const PropList&) = delete;
};

H5::FileAccPropList file_access() {
  H5::FileAccPropList fapl;
  // STRONG: closing the file closes everything still open in it.
  c_check(H5Pset_fclose_degree(fapl.getId(), H5F_CLOSE_STRONG), "H5Pset_fclose_degree");
  // Lock as usual, but do not fail on file systems without locking support (NFS, some FUSE).
  c_check(H5Pset_file_locking(fapl.getId(), true, true), "H5Pset_file_locking");
  return fapl;
}

/// Access for a file built in memory: the core driver, growing by 1 MiB, no backing store.
H5::FileAccPropList memory_file_access() {
  H5::FileAccPropList fapl = file_access();
  c_check(H5Pset_fapl_core(fapl.getId(), std::size_t{1} << 20, 0), "H5Pset_fapl_core");
  return fapl;
}

const char* class_name(H5T_class_t c) {
  switch (c) {
    case H5T_INTEGER: return "integer";
    case H5T_FLOAT: return "floating-point";
    case H5T_STRING: return "string";
    case H5T_COMPOUND: return "compound";
    case H5T_ENUM: return "enum";
    case H5T_ARRAY: return "array";
    case H5T_VLEN: return "variable-length";
    default: return "non-numeric";
  }
}

/// A group or dataset at a path (H5::H5Object itself cannot be owned: its destructor is
/// protected).
struct Object {
  std::variant<H5::Group, H5::DataSet> handle;
  H5::H5Object* operator->() {
    return std::visit([](auto& o) -> H5::H5Object* { return &o; }, handle);
  }
};

enum class Kind { missing, group, dataset, other };

Kind kind_of(const H5::Group& parent, const std::string& name) {
  if (!parent.nameExists(name)) return Kind::missing;
  switch (parent.childObjType(name)) {
    case H5O_TYPE_GROUP: return Kind::group;
    case H5O_TYPE_DATASET: return Kind::dataset;
    default: return Kind::other;
  }
}

/// Names in creation order if tracked, else in name order. `get(index_type, i, buf, size)`
/// wraps H5Aget_name_by_idx or H5Lget_name_by_idx.
template <typename GetName>
std::vector<std::string> names_by_index(hsize_t count, GetName get) {
  std::vector<std::string> names;
  H5_index_t index = H5_INDEX_CRT_ORDER;
  if (count > 0 && get(index, hsize_t{0}, nullptr, std::size_t{0}) < 0) {
    H5Eclear2(H5E_DEFAULT);  // not written with creation-order tracking
    index = H5_INDEX_NAME;
  }
  for (hsize_t i = 0; i < count; ++i) {
    const ssize_t len = get(index, i, nullptr, std::size_t{0});
    if (len < 0) throw H5::Exception("get_name_by_idx", "cannot read a name");
    std::string name(static_cast<std::size_t>(len) + 1, '\0');
    if (get(index, i, name.data(), name.size()) < 0) {
      throw H5::Exception("get_name_by_idx", "cannot read a name");
    }
    name.resize(static_cast<std::size_t>(len));
    names.push_back(std::move(name));
  }
  return names;
}

}  // namespace

// =============================================================================================
// Writer
// =============================================================================================

namespace detail {

struct WriterState {
  std::string path;  // final
  std::string tmp;   // path + ".tmp"
  std::optional<H5::H5File> file;
  bool committed = false;

  WriterState() = default;
  WriterState(const WriterState&) = delete;
  WriterState& operator=(const WriterState&) = delete;

  /// Not committed: discard the in-memory image (nothing is on disk).
  ~WriterState() {
    if (committed) return;
    try {
      if (file) file->close();
    } catch (...) {  // nothing useful to do with a close error while discarding the file
    }
    file.reset();
  }

  H5::H5File& open_file(const std::string& what) {
    if (committed) fail(path, what + ": the file was already committed");
    if (!file) fail(tmp, what + ": the file is not open");
    return *file;
  }

  /// The group at `abs` (normalized), creating it and its parents if missing.
  H5::Group ensure_group(const std::string& abs) {
    H5::Group g = file->openGroup("/");
    std::string at;
    for (const auto& part : split(abs)) {
      at += "/" + part;
      switch (kind_of(g, part)) {
        case Kind::group: break;
        case Kind::missing: {
          PropList gcpl(H5P_GROUP_CREATE);
          c_check(H5Pset_link_creation_order(gcpl.id, crt_order), "H5Pset_link_creation_order");
          c_check(H5Pset_attr_creation_order(gcpl.id, crt_order), "H5Pset_attr_creation_order");
          const hid_t id = H5Gcreate2(g.getId(), part.c_str(), H5P_DEFAULT, gcpl.id, H5P_DEFAULT);
          c_check(static_cast<herr_t>(id < 0 ? -1 : 0), "H5Gcreate2");
          H5Gclose(id);
          break;
        }
        default: fail(tmp, quote(at) + " exists and is not a group");
      }
      g = g.openGroup(part);
    }
    return g;
  }

  /// The object for attributes at `abs`: an existing dataset, or a group (created if missing).
  Object attr_target(const std::string& abs) {
    const auto parts = split(abs);
    if (!parts.empty()) {
      const std::string parent = abs.substr(0, abs.size() - parts.back().size() - 1);
      if (exists_group(parent)) {
        H5::Group p = file->openGroup(parent.empty() ? "/" : parent);
        if (kind_of(p, parts.back()) == Kind::dataset) {
          return Object{p.openDataSet(parts.back())};
        }
      }
    }
    return Object{ensure_group(abs)};
  }

  bool exists_group(const std::string& abs) {
    H5::Group g = file->openGroup("/");
    for (const auto& part : split(abs)) {
      if (kind_of(g, part) != Kind::group) return false;
      g = g.openGroup(part);
    }
    return true;
  }

  /// Creates attribute `name` on the object at `object` (replacing it) and writes it.
  template <typename Write>
  void write_attr(std::string_view object, std::string_view name, const H5::DataType& type,
                  const H5::DataSpace& space, Write write) {
    const std::string abs = normalize(object);
    const std::string what = "writing attribute " + quote(name) + " on " + quote(abs);
    open_file(what);
    guard(tmp, what, [&] {
      Object o = attr_target(abs);
      const std::string n(name);
      if (o->attrExists(n)) o->removeAttr(n);
      H5::Attribute a = o->createAttribute(n, type, space);
      write(a);
    });
  }

  void write_dataset(std::string_view path_in, const std::vector<hsize_t>& dims,
                     const double* data) {
    const std::string abs = normalize(path_in);
    const std::string what = "writing dataset " + quote(abs);
    open_file(what);
    const auto parts = split(abs);
    if (parts.empty()) fail(tmp, what + ": the root group cannot be a dataset");
    guard(tmp, what, [&] {
      const std::string parent = abs.substr(0, abs.size() - parts.back().size() - 1);
      H5::Group p = ensure_group(parent);
      switch (kind_of(p, parts.back())) {
        case Kind::missing: break;
        case Kind::dataset: p.unlink(parts.back()); break;
        default: fail(tmp, what + ": a group of that name exists");
      }
      H5::DataSpace space(static_cast<int>(dims.size()), dims.data());
      H5::DSetCreatPropList dcpl;
      c_check(H5Pset_attr_creation_order(dcpl.getId(), crt_order), "H5Pset_attr_creation_order");
      H5::DataSet ds = p.createDataSet(parts.back(), H5::PredType::IEEE_F64LE, space, dcpl);
      std::size_t count = 1;
      for (hsize_t d : dims) count *= static_cast<std::size_t>(d);
      if (count > 0) ds.write(data, H5::PredType::NATIVE_DOUBLE);
    });
  }
};

}  // namespace detail

Writer::Writer(std::string path) : impl_(std::make_unique<detail::WriterState>()) {
  H5::Exception::dontPrint();
  impl_->path = std::move(path);
  // The image lives in memory (core driver, no backing store): HDF5 never writes to disk, so a
  // full disk cannot fail inside HDF5's close path; commit() hands the bytes to the atomic
  // writer, which checks every write. The name only identifies the image inside HDF5.
  impl_->tmp = core::unique_temp_path(impl_->path).string();
  {
    std::error_code ec;
    const auto parent = std::filesystem::path(impl_->path).parent_path();
    if (!parent.empty() && !std::filesystem::is_directory(parent, ec))
      fail(impl_->path, "cannot create file: directory " + quote(parent.string()) + ": No such file or directory");
  }
  // The property lists outlive the guard: closing them while an exception unwinds would
  // clear the HDF5 error stack that guard() reads the reason from (every API call does).
  H5::FileCreatPropList fcpl;
  std::optional<H5::FileAccPropList> fapl;
  guard(impl_->tmp, "cannot create file", [&] {
    c_check(H5Pset_link_creation_order(fcpl.getId(), crt_order), "H5Pset_link_creation_order");
    c_check(H5Pset_attr_creation_order(fcpl.getId(), crt_order), "H5Pset_attr_creation_order");
    fapl.emplace(memory_file_access());
    impl_->file.emplace(impl_->tmp, H5F_ACC_TRUNC, fcpl, *fapl);
  });
}

Writer::~Writer() = default;
Writer::Writer(Writer&&) noexcept = default;
Writer& Writer::operator=(Writer&&) noexcept = default;

const std::string& Writer::path() const noexcept { return impl_->path; }
std::string Writer::temp_path() const { return impl_->tmp; }
bool Writer::committed() const noexcept { return impl_->committed; }

void Writer::attr(std::string_view object, std::string_view name, std::string_view value) {
  H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
  type.setCset(H5T_CSET_UTF8);
  impl_->write_attr(object, name, type, H5::DataSpace(H5S_SCALAR),
                    [&](H5::Attribute& a) { a.write(type, std::string(value)); });
}

void Writer::attr(std::string_view object, std::string_view name, double value) {
  impl_->write_attr(object, name, H5::PredType::IEEE_F64LE, H5::DataSpace(H5S_SCALAR),
                    [&](H5::Attribute& a) { a.write(H5::PredType::NATIVE_DOUBLE, &value); });
}

void Writer::attr_integer(std::string_view object, std::string_view name, std::int64_t value) {
  impl_->write_attr(object, name, H5::PredType::STD_I64LE, H5::DataSpace(H5S_SCALAR),
                    [&](H5::Attribute& a) { a.write(H5::PredType::NATIVE_INT64, &value); });
}

void Writer::attr(std::string_view object, std::string_view name,
                  std::span<const double> values) {
  const hsize_t n = values.size();
  impl_->write_attr(object, name, H5::PredType::IEEE_F64LE, H5::DataSpace(1, &n),
                    [&](H5::Attribute& a) {
                      if (n > 0) a.write(H5::PredType::NATIVE_DOUBLE, values.data());
                    });
}

void Writer::attr(std::string_view object, std::string_view name, std::span<const int> values) {
  const hsize_t n = values.size();
  impl_->write_attr(object, name, H5::PredType::STD_I32LE, H5::DataSpace(1, &n),
                    [&](H5::Attribute& a) {
                      if (n > 0) a.write(H5::PredType::NATIVE_INT, values.data());
                    });
}

void Writer::dataset(std::string_view path, std::span<const double> values) {
  impl_->write_dataset(path, {values.size()}, values.data());
}

void Writer::dataset(std::string_view path, std::size_t rows, std::size_t cols,
                     std::span<const double> row_major) {
  if (row_major.size() != rows * cols) {
    throw std::invalid_argument("h5::Writer::dataset " + quote(normalize(path)) + ": " +
                                std::to_string(rows) + " x " + std::to_string(cols) +
                                " needs " + std::to_string(rows * cols) + " values, got " +
                                std::to_string(row_major.size()));
  }
  impl_->write_dataset(path, {rows, cols}, row_major.data());
}

void Writer::commit() {
  const std::string bytes = image();
  core::write_file_atomic(impl_->path, bytes);
}

std::string Writer::image() {
  detail::WriterState& s = *impl_;
  s.open_file("commit");
  std::string image;
  guard(s.path, "building the file image", [&] {
    const hid_t id = s.file->getId();
    c_check(H5Fflush(id, H5F_SCOPE_GLOBAL), "H5Fflush");
    const ssize_t size = H5Fget_file_image(id, nullptr, 0);
    c_check(size < 0 ? herr_t{-1} : herr_t{0}, "H5Fget_file_image");
    image.resize(static_cast<std::size_t>(size));
    c_check(H5Fget_file_image(id, image.data(), image.size()) < 0 ? herr_t{-1} : herr_t{0}, "H5Fget_file_image");
    s.file->close();
  });
  s.file.reset();
  s.committed = true;  // the in-memory file is closed either way; a failed write leaves nothing
  return image;
}

// =============================================================================================
// Reader
// =============================================================================================

namespace detail {

struct ReaderState {
  std::string path;
  H5::H5File file;

  /// Kind of the object at `abs`, walking the path one link at a time.
  Kind kind(const std::string& abs) const {
    const auto parts = split(abs);
    if (parts.empty()) return Kind::group;
    H5::Group g = file.openGroup("/");
    for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
      if (kind_of(g, parts[i]) != Kind::group) return Kind::missing;
      g = g.openGroup(parts[i]);
    }
    return kind_of(g, parts.back());
  }

  Object open(const std::string& abs) const {
    switch (kind(abs)) {
      case Kind::group: return Object{file.openGroup(abs)};
      case Kind::dataset: return Object{file.openDataSet(abs)};
      case Kind::missing: fail(path, "no object " + quote(abs));
      default: fail(path, quote(abs) + " is neither a group nor a dataset");
    }
  }

  H5::DataSet open_dataset(const std::string& abs) const {
    switch (kind(abs)) {
      case Kind::dataset: return file.openDataSet(abs);
      case Kind::missing: fail(path, "no dataset " + quote(abs));
      default: fail(path, quote(abs) + " is not a dataset");
    }
  }

  /// Opens attribute `name` of `object` and checks it holds a type of one of `classes`.
  template <typename Read>
  auto read_attr(std::string_view object, std::string_view name,
                 std::initializer_list<H5T_class_t> classes, const char* wanted, Read read) const {
    const std::string abs = normalize(object);
    const std::string what = "attribute " + quote(name) + " on " + quote(abs);
    return guard(path, "reading " + what, [&] {
      Object o = open(abs);
      const std::string n(name);
      if (!o->attrExists(n)) fail(path, "no " + what);
      H5::Attribute a = o->openAttribute(n);
      const H5T_class_t c = a.getTypeClass();
      if (std::find(classes.begin(), classes.end(), c) == classes.end()) {
        fail(path, what + " is " + class_name(c) + ", not " + wanted);
      }
      const auto count = static_cast<std::size_t>(a.getSpace().getSimpleExtentNpoints());
      return read(a, count, what);
    });
  }

  template <typename T>
  T read_scalar(std::string_view object, std::string_view name,
                std::initializer_list<H5T_class_t> classes, const char* wanted,
                const H5::PredType& mem) const {
    return read_attr(object, name, classes, wanted,
                     [&](H5::Attribute& a, std::size_t count, const std::string& what) {
                       if (count != 1) {
                         fail(path, what + " has " + std::to_string(count) +
                                        " values, expected a scalar");
                       }
                       T v{};
                       a.read(mem, &v);
                       return v;
                     });
  }

  template <typename T>
  std::vector<T> read_vector(std::string_view object, std::string_view name,
                             std::initializer_list<H5T_class_t> classes, const char* wanted,
                             const H5::PredType& mem) const {
    return read_attr(object, name, classes, wanted,
                     [&](H5::Attribute& a, std::size_t count, const std::string&) {
                       std::vector<T> v(count);
                       if (count > 0) a.read(mem, v.data());
                       return v;
                     });
  }
};

}  // namespace detail

Reader::Reader(std::string path) : impl_(std::make_unique<detail::ReaderState>()) {
  H5::Exception::dontPrint();
  impl_->path = std::move(path);
  const std::string& p = impl_->path;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(p, ec)) fail(p, "no such file");
  std::optional<H5::FileAccPropList> fapl;  // outlives the guard, as in Writer::Writer
  guard(p, "cannot open file", [&] {
    if (!H5::H5File::isHdf5(p)) fail(p, "not an HDF5 file");
    fapl.emplace(file_access());
    impl_->file = H5::H5File(p, H5F_ACC_RDONLY, H5::FileCreatPropList::DEFAULT, *fapl);
  });
}

Reader::~Reader() = default;
Reader::Reader(Reader&&) noexcept = default;
Reader& Reader::operator=(Reader&&) noexcept = default;

const std::string& Reader::path() const noexcept { return impl_->path; }

bool Reader::exists(std::string_view object) const {
  return guard(impl_->path, "looking up " + quote(normalize(object)),
               [&] { return impl_->kind(normalize(object)) != Kind::missing; });
}

bool Reader::is_group(std::string_view object) const {
  return guard(impl_->path, "looking up " + quote(normalize(object)),
               [&] { return impl_->kind(normalize(object)) == Kind::group; });
}

bool Reader::is_dataset(std::string_view object) const {
  return guard(impl_->path, "looking up " + quote(normalize(object)),
               [&] { return impl_->kind(normalize(object)) == Kind::dataset; });
}

bool Reader::has_attr(std::string_view object, std::string_view name) const {
  const std::string abs = normalize(object);
  return guard(impl_->path, "looking up attribute " + quote(name) + " on " + quote(abs), [&] {
    return impl_->kind(abs) != Kind::missing && impl_->open(abs)->attrExists(std::string(name));
  });
}

std::vector<std::string> Reader::attr_names(std::string_view object) const {
  const std::string abs = normalize(object);
  return guard(impl_->path, "listing attributes of " + quote(abs), [&] {
    Object o = impl_->open(abs);
    const hid_t id = o->getId();
    return names_by_index(static_cast<hsize_t>(o->getNumAttrs()),
                          [id](H5_index_t idx, hsize_t i, char* buf, std::size_t size) {
                            return H5Aget_name_by_idx(id, ".", idx, H5_ITER_INC, i, buf, size,
                                                      H5P_DEFAULT);
                          });
  });
}

std::vector<std::string> Reader::children(std::string_view group) const {
  const std::string abs = normalize(group);
  return guard(impl_->path, "listing children of " + quote(abs), [&] {
    const Kind k = impl_->kind(abs);
    if (k == Kind::missing) fail(impl_->path, "no group " + quote(abs));
    if (k != Kind::group) fail(impl_->path, quote(abs) + " is not a group");
    H5::Group g = impl_->file.openGroup(abs);
    const hid_t id = g.getId();
    return names_by_index(g.getNumObjs(),
                          [id](H5_index_t idx, hsize_t i, char* buf, std::size_t size) {
                            return H5Lget_name_by_idx(id, ".", idx, H5_ITER_INC, i, buf, size,
                                                      H5P_DEFAULT);
                          });
  });
}

std::string Reader::attr_string(std::string_view object, std::string_view name) const {
  return impl_->read_attr(object, name, {H5T_STRING}, "a string",
                          [&](H5::Attribute& a, std::size_t count, const std::string& what) {
                            if (count != 1) {
                              fail(impl_->path, what + " has " + std::to_string(count) +
                                                    " strings, expected one");
                            }
                            std::string v;
                            a.read(a.getStrType(), v);
                            return v;
                          });
}

double Reader::attr_double(std::string_view object, std::string_view name) const {
  return impl_->read_scalar<double>(object, name, {H5T_FLOAT, H5T_INTEGER}, "a number",
                                    H5::PredType::NATIVE_DOUBLE);
}

std::int64_t Reader::attr_int(std::string_view object, std::string_view name) const {
  return impl_->read_scalar<std::int64_t>(object, name, {H5T_INTEGER}, "an integer",
                                          H5::PredType::NATIVE_INT64);
}

std::vector<double> Reader::attr_doubles(std::string_view object, std::string_view name) const {
  return impl_->read_vector<double>(object, name, {H5T_FLOAT, H5T_INTEGER}, "numbers",
                                    H5::PredType::NATIVE_DOUBLE);
}

std::vector<int> Reader::attr_ints(std::string_view object, std::string_view name) const {
  return impl_->read_vector<int>(object, name, {H5T_INTEGER}, "integers",
                                 H5::PredType::NATIVE_INT);
}

std::vector<std::size_t> Reader::shape(std::string_view dataset) const {
  const std::string abs = normalize(dataset);
  return guard(impl_->path, "reading the shape of dataset " + quote(abs), [&] {
    H5::DataSpace space = impl_->open_dataset(abs).getSpace();
    const int rank = space.getSimpleExtentNdims();
    std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
    if (rank > 0) space.getSimpleExtentDims(dims.data());
    return std::vector<std::size_t>(dims.begin(), dims.end());
  });
}

Array Reader::dataset(std::string_view path, std::size_t max_values) const {
  const std::string abs = normalize(path);
  return guard(impl_->path, "reading dataset " + quote(abs), [&] {
    H5::DataSet ds = impl_->open_dataset(abs);
    const H5T_class_t c = ds.getTypeClass();
    if (c != H5T_FLOAT && c != H5T_INTEGER) {
      fail(impl_->path, "dataset " + quote(abs) + " is " + class_name(c) + ", not numbers");
    }
    H5::DataSpace space = ds.getSpace();
    const int rank = space.getSimpleExtentNdims();
    std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
    if (rank > 0) space.getSimpleExtentDims(dims.data());
    Array out;
    out.shape.assign(dims.begin(), dims.end());
    std::size_t points = 1;  // the product of the extents, saturating (a crafted file may overflow it)
    for (const hsize_t d : dims) points = (d != 0 && points > max_values / d + 1) ? max_values + 1 : points * d;
    if (points > max_values) {
      std::string shape;
      for (const hsize_t d : dims) shape += (shape.empty() ? "" : " x ") + std::to_string(d);
      fail(impl_->path, "dataset " + quote(abs) + " declares " + shape + " values, more than the " +
                            std::to_string(max_values) + " qsfv reads");
    }
    out.data.resize(static_cast<std::size_t>(space.getSimpleExtentNpoints()));
    if (!out.data.empty()) ds.read(out.data.data(), H5::PredType::NATIVE_DOUBLE);
    return out;
  });
}

RowMatrix Reader::matrix(std::string_view path) const {
  Array a = dataset(path);
  if (a.rank() > 2) {
    fail(impl_->path, "dataset " + quote(normalize(path)) + " has rank " +
                          std::to_string(a.rank()) + ", not 1 or 2");
  }
  RowMatrix m(static_cast<Eigen::Index>(a.rows()), static_cast<Eigen::Index>(a.cols()));
  std::copy(a.data.begin(), a.data.end(), m.data());
  return m;
}

}  // namespace core::h5
