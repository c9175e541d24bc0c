// std::thread parallel-for of the OpenVINO ops (parallel.h).
#include "parallel.h"

#include <algorithm>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace rgd3d_plugin {
namespace openvino {
namespace {

void run_in_threads(int64_t begin, int64_t end, int64_t grain, const core::ParallelBody& body) {
  if (begin >= end) return;
  const int64_t range = end - begin, min_chunk = std::max<int64_t>(grain, 1);
  const int64_t threads = std::max<int64_t>(std::thread::hardware_concurrency(), 1);
  const int64_t chunks = std::min(threads, (range + min_chunk - 1) / min_chunk);
  if (chunks <= 1) {
    body(begin, end);
    return;
  }
  const int64_t step = (range + chunks - 1) / chunks;
  std::exception_ptr first_error;
  std::mutex error_mutex;
  const auto run_chunk = [&](int64_t lo) {
    try {
      body(lo, std::min(lo + step, end));
    } catch (...) {
      const std::lock_guard<std::mutex> lock(error_mutex);
      if (!first_error) first_error = std::current_exception();
    }
  };
  std::vector<std::thread> workers;
  workers.reserve(chunks - 1);
  for (int64_t lo = begin + step; lo < end; lo += step) workers.emplace_back(run_chunk, lo);
  run_chunk(begin);
  for (auto& worker : workers) worker.join();
  if (first_error) std::rethrow_exception(first_error);
}

}  // namespace

const core::ParallelFor& thread_parallel_for() {
  static const core::ParallelFor parallel_for = run_in_threads;
  return parallel_for;
}

}  // namespace openvino
}  // namespace rgd3d_plugin
