#pragma once
// Progress callback handed to long stages. Library code never prints: the CLI turns these calls
// into "stage  42%  3.1 s" lines on stderr (or ignores them under --quiet).
#include <functional>
#include <string_view>

namespace hf {

// stage: short stage name ("grid", "smoothing"); fraction in [0, 1]; detail: free text or empty.
using ProgressFn = std::function<void(std::string_view stage, double fraction, std::string_view detail)>;

inline void report_progress(const ProgressFn& fn, std::string_view stage, double fraction,
                            std::string_view detail = {}) {
  if (fn) fn(stage, fraction, detail);
}

}  // namespace hf
