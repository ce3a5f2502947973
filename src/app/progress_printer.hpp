#pragma once
// Turns ProgressFn calls into stderr lines: "[  12.3 s] smoothing  40%  step 3/6".
// Lines are throttled (a new stage, or every 10% / 2 s) so a log stays readable.
#include <chrono>
#include <cstdio>
#include <string>

#include "src/common/progress.hpp"

namespace hf::app {

class ProgressPrinter {
 public:
  explicit ProgressPrinter(bool quiet) : quiet_(quiet), start_(std::chrono::steady_clock::now()) {}

  ProgressFn callback() {
    if (quiet_) return {};
    return [this](std::string_view stage, double fraction, std::string_view detail) { print(stage, fraction, detail); };
  }

 private:
  void print(std::string_view stage, double fraction, std::string_view detail) {
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const bool new_stage = stage != last_stage_;
    if (!new_stage && fraction < 1.0 && fraction - last_fraction_ < 0.1 && t - last_time_ < 2.0) return;
    std::fprintf(stderr, "[%7.1f s] %-12.*s %3.0f%%  %.*s\n", t, static_cast<int>(stage.size()), stage.data(),
                 100.0 * fraction, static_cast<int>(detail.size()), detail.data());
    last_stage_ = std::string(stage);
    last_fraction_ = fraction;
    last_time_ = t;
  }

  bool quiet_;
  std::chrono::steady_clock::time_point start_;
  std::string last_stage_;
  double last_fraction_ = 0.0;
  double last_time_ = -1e9;
};

}  // namespace hf::app
