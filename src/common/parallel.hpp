#pragma once
// One small thread pool for the stages whose work items are independent (classification, sizing):
// items are handed out in chunks of 256; each item must write only its own results, so the outcome
// does not depend on the thread count. The first exception is rethrown once every thread stopped.
#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace hf {

// Runs body(i) for i in [0, n) on `threads` threads (fewer when n is small).
template <class Body>
void parallel_for(long n, int threads, const Body& body) {
  if (n <= 0) return;
  threads = static_cast<int>(std::min<long>(threads, (n + 255) / 256));
  if (threads <= 1) {
    for (long i = 0; i < n; ++i) body(i);
    return;
  }
  std::atomic<long> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&] {
    try {
      for (;;) {
        const long b = next.fetch_add(256);
        if (b >= n) break;
        const long e = std::min(n, b + 256);
        for (long i = b; i < e; ++i) body(i);
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
      next = n;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace hf
