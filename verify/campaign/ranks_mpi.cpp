// MPI ranks of a campaign (Open MPI): see verify/campaign/ranks.hpp.
#include "verify/campaign/ranks.hpp"

// The C API only: Open MPI's deprecated C++ bindings would need libmpi_cxx.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>

#include <cstdlib>
#include <mutex>
#include <stdexcept>

namespace verify::ranks {

namespace {
/// Started by mpirun / mpiexec? (Open MPI and PMIx set these; a plain start sets none, and then
/// MPI is not touched at all: no singleton start-up, no network probing.)
bool launched_by_mpirun() {
  return std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMIX_RANK") || std::getenv("PMI_SIZE");
}
void require(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw std::runtime_error(std::string("MPI: ") + what + " failed");
}
}  // namespace

bool built_with_mpi() { return true; }

World init(int* argc, char*** argv) {
  World w;
  if (!launched_by_mpirun()) return w;
  // SERIALIZED: the campaign's OpenMP threads draw run indices from the SharedCounter, one call
  // at a time (its mutex).
  int provided = 0;
  require(MPI_Init_thread(argc, argv, MPI_THREAD_SERIALIZED, &provided), "MPI_Init_thread");
  w.mpi = true;
  if (provided < MPI_THREAD_SERIALIZED) throw std::runtime_error("MPI: the library does not provide MPI_THREAD_SERIALIZED");
  require(MPI_Comm_rank(MPI_COMM_WORLD, &w.rank), "MPI_Comm_rank");
  require(MPI_Comm_size(MPI_COMM_WORLD, &w.size), "MPI_Comm_size");
  return w;
}

void finalize(const World& w) {
  if (w.mpi) MPI_Finalize();
}

std::vector<std::string> gather(const World& w, const std::string& local) {
  if (!w.mpi) return {local};
  const int len = static_cast<int>(local.size());
  std::vector<int> lens(static_cast<std::size_t>(w.size)), offs(static_cast<std::size_t>(w.size));
  require(MPI_Gather(&len, 1, MPI_INT, lens.data(), 1, MPI_INT, 0, MPI_COMM_WORLD), "MPI_Gather");
  std::string all;
  if (w.rank == 0) {
    long total = 0;
    for (int r = 0; r < w.size; ++r) offs[static_cast<std::size_t>(r)] = static_cast<int>(total), total += lens[static_cast<std::size_t>(r)];
    if (total > 1'000'000'000L) throw std::runtime_error("MPI: gathered campaign summaries exceed 1 GB");
    all.resize(static_cast<std::size_t>(total));
  }
  require(MPI_Gatherv(local.data(), len, MPI_CHAR, all.data(), lens.data(), offs.data(), MPI_CHAR, 0, MPI_COMM_WORLD),
          "MPI_Gatherv");
  if (w.rank != 0) return {};
  std::vector<std::string> parts;
  for (int r = 0; r < w.size; ++r)
    parts.push_back(all.substr(static_cast<std::size_t>(offs[static_cast<std::size_t>(r)]), static_cast<std::size_t>(lens[static_cast<std::size_t>(r)])));
  return parts;
}

int broadcast(const World& w, int value) {
  if (!w.mpi) return value;
  require(MPI_Bcast(&value, 1, MPI_INT, 0, MPI_COMM_WORLD), "MPI_Bcast");
  return value;
}

void abort_all(const World& w, int code) {
  if (w.mpi && w.size > 1) MPI_Abort(MPI_COMM_WORLD, code);
}

// One long on rank 0, exposed to every rank; next() is an atomic fetch-and-add on it under a
// passive-target lock_all epoch that lasts the counter's life.
struct SharedCounter::Impl {
  MPI_Win win = MPI_WIN_NULL;
  long* base = nullptr;
  std::mutex mu;
};

SharedCounter::SharedCounter(const World& w) {
  if (!w.mpi) return;
  impl_ = std::make_unique<Impl>();
  const MPI_Aint bytes = w.rank == 0 ? static_cast<MPI_Aint>(sizeof(long)) : 0;
  require(MPI_Win_allocate(bytes, sizeof(long), MPI_INFO_NULL, MPI_COMM_WORLD, &impl_->base, &impl_->win), "MPI_Win_allocate");
  require(MPI_Win_lock_all(0, impl_->win), "MPI_Win_lock_all");
  if (w.rank == 0) {
    *impl_->base = 0;  // a local store in the epoch, made visible to the window by MPI_Win_sync
    require(MPI_Win_sync(impl_->win), "MPI_Win_sync");
  }
  require(MPI_Barrier(MPI_COMM_WORLD), "MPI_Barrier");  // rank 0's zero is in place before anyone draws
}

SharedCounter::~SharedCounter() {
  if (!impl_) return;
  MPI_Win_unlock_all(impl_->win);
  MPI_Win_free(&impl_->win);
}

long SharedCounter::next() {
  if (!impl_) return local_.fetch_add(1);
  std::lock_guard<std::mutex> lock(impl_->mu);
  const long one = 1;
  long got = 0;
  require(MPI_Fetch_and_op(&one, &got, MPI_LONG, 0, 0, MPI_SUM, impl_->win), "MPI_Fetch_and_op");
  require(MPI_Win_flush(0, impl_->win), "MPI_Win_flush");
  return got;
}

namespace {
bool g_failure_agreed = false;  // set on the main thread before an agreed throw
}  // namespace
void mark_failure_agreed() { g_failure_agreed = true; }
bool failure_agreed() { return g_failure_agreed; }

}  // namespace verify::ranks
