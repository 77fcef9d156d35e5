// The world of one (qsfv built without MPI): see verify/campaign/ranks.hpp.
#include "verify/campaign/ranks.hpp"

namespace verify::ranks {

bool built_with_mpi() { return false; }
World init(int*, char***) { return {}; }
void finalize(const World&) {}
std::vector<std::string> gather(const World&, const std::string& local) { return {local}; }
int broadcast(const World&, int value) { return value; }
void abort_all(const World&, int) {}

struct SharedCounter::Impl {};
SharedCounter::SharedCounter(const World&) {}
SharedCounter::~SharedCounter() = default;
long SharedCounter::next() { return local_.fetch_add(1); }
void mark_failure_agreed() {}
bool failure_agreed() { return true; }

}  // namespace verify::ranks
