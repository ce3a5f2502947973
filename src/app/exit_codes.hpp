#pragma once
// Exit codes of the hexforge command (documented in README "Exit codes").
namespace hf::app {
enum ExitCode : int {
  kOk = 0,
  kInternalError = 1,    // a bug: an invariant broke, or an unexpected exception
  kUsageError = 2,       // bad command line or option value
  kBadInput = 3,         // unreadable or broken input surface / mesh / scenario file
  kTopologyError = 4,    // the primitive mesh cannot keep the part's topology, curves or patches at this resolution
  kIoError = 5,          // a file could not be written or read at the OS level
  kBelowQuality = 6,     // mesh written, but below --min-scaled-jacobian, or a scenario failed
};
}  // namespace hf::app
