// verify/campaign/ranks.hpp — the processes of a campaign: one, or the ranks of an MPI job.
//
// A campaign's runs are handed out one at a time, on request, by a counter every rank and thread
// draws from (SharedCounter: MPI one-sided fetch-and-add on a window of rank 0), so a rank whose
// runs end early takes more of them; rank 0 gathers the per-run summaries and writes the files.
// Every run is seeded by its index alone, so who runs it cannot change its result. MPI is initialised only when the process
// was started by mpirun/mpiexec (PMIx / Open MPI environment) and qsfv was built with MPI
// (find_package(MPI), -DQSFV_MPI=ON, the default when Open MPI is installed); otherwise this is a
// world of one and the same binary runs without mpirun. Implemented in verify/campaign/ranks_mpi.cpp or
// verify/campaign/ranks_serial.cpp (CMake picks one).
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <vector>

namespace verify::ranks {

struct World {
  int rank = 0, size = 1;
  bool mpi = false;  ///< MPI was initialised (finalize at exit)
};

/// Was this binary built with MPI support?
bool built_with_mpi();
/// Initialise MPI if launched by mpirun, else a world of one. Call once, before any other rank function.
World init(int* argc, char*** argv);
/// Finalize MPI (no-op in a world of one).
void finalize(const World& w);
/// Rank 0 receives every rank's text, indexed by rank; the other ranks receive an empty vector.
std::vector<std::string> gather(const World& w, const std::string& local);
/// Rank 0's value on every rank.
int broadcast(const World& w, int value);
/// 0, 1, 2, … across all ranks and threads of the job, each value exactly once, in the order asked
/// (MPI: MPI_Fetch_and_op on a window of rank 0, MPI_THREAD_SERIALIZED; a world of one: an atomic).
/// Construction and destruction are collective: every rank makes one and lets it go.
class SharedCounter {
 public:
  explicit SharedCounter(const World& w);
  ~SharedCounter();
  SharedCounter(const SharedCounter&) = delete;
  SharedCounter& operator=(const SharedCounter&) = delete;
  /// The next value; thread-safe.
  long next();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<long> local_{0};
};

/// Ends every rank at once with exit status `code` (MPI_Abort): for an error that only this rank
/// saw, while the others may be waiting in a collective call. No-op in a world of one.
void abort_all(const World& w, int code);

/// An error every rank raises together (after agreeing on it, e.g. by broadcast): the ranks then
/// end normally with the same exit code and only rank 0 prints it. Any other error on a rank of
/// an MPI job ends all ranks with abort_all.
void mark_failure_agreed();
bool failure_agreed();

}  // namespace verify::ranks
