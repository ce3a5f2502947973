#pragma once
// What every reader checks before it reads an input file, so that a missing file, a folder or a
// device (a symlink to /dev/zero) is the same bad-input error (exit 3) in every command, and no
// reader reads without end. Header-only: geometry/ (surfaces), src/ (hex meshes, feature files)
// and the pipeline (scenarios) all read this way.
#include <sys/stat.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <string>

#include "src/common/errors.hpp"

namespace hf {

// The most a reader takes from a stream that is not a regular file (a pipe): past it, the input
// is refused rather than read without end. Regular files are memory-mapped or sized up front.
constexpr std::uint64_t kMaxStreamedInputBytes = std::uint64_t{1} << 30;  // 1 GiB

// Throws InputError naming the file when it does not exist, cannot be stat'ed, or is a folder or a
// device. Pipes and FIFOs pass (read them with at most kMaxStreamedInputBytes).
inline void require_input_file(const std::string& path, const std::string& what = "input file") {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw InputError(path, "cannot open the " + what + ": " + std::strerror(errno), {},
                     "check the path and the file's permissions");
  if (S_ISDIR(st.st_mode)) throw InputError(path, "is a directory (folder), not a " + what);
  if (S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode) || S_ISSOCK(st.st_mode))
    throw InputError(path, "is a device or socket, not a regular file (" + what + ")");
}

}  // namespace hf
