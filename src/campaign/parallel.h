#pragma once
// A fixed pool of std::thread workers over a list of independent tasks. Results go into slots
// indexed by task, so what a caller gets does not depend on the number of workers or on the order
// in which tasks finish; only the progress lines do.
#include <cstddef>
#include <functional>

namespace vsds::campaign {

// Workers used for `jobs`: jobs itself when > 0, else one per core
// (std::thread::hardware_concurrency, at least 1).
int WorkerCount(int jobs);

// Runs task(0) ... task(count - 1) on min(WorkerCount(jobs), count) threads, each worker taking
// the next unclaimed index. Every task runs even when another throws; afterwards the exception of
// the lowest-indexed failing task is rethrown (the same one for any number of workers).
void RunParallel(size_t count, int jobs, const std::function<void(size_t index)>& task);

}  // namespace vsds::campaign
