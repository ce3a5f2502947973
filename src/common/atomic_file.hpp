#pragma once
// Whole-file writes that never leave a half-written file at the destination: the content goes to a
// temporary next to it (same file system, so the rename is atomic) and is renamed over it only when
// complete; on any failure the temporary is removed and the destination is untouched. Header-only:
// geometry/ (surfaces), src/ (hex meshes) and the pipeline (reports) all write this way.
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <functional>
#include <fstream>
#include <string>

#include "src/common/errors.hpp"

namespace hf {

// Runs body(temp_path) for a temporary file next to `path`, then renames it over `path`. Any
// exception (or a failed rename) removes the temporary; non-hf exceptions become IoError.
inline void write_atomically(const std::string& path, const std::function<void(const std::string& temp_path)>& body) {
  static std::atomic<unsigned> counter{0};
  // A short name in the same folder (same file system: the rename is atomic). Not the destination's
  // name plus a suffix: a destination name near the 255-byte limit would leave no room for it.
  const std::string::size_type slash = path.find_last_of('/');
  const std::string folder = slash == std::string::npos ? std::string() : path.substr(0, slash + 1);
  const std::string temp =
      folder + ".hexforge.tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  try {
    body(temp);
  } catch (const Error&) {
    std::remove(temp.c_str());
    throw;
  } catch (const std::exception& e) {
    std::remove(temp.c_str());
    throw IoError("cannot write " + path + ": " + e.what());
  }
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(temp.c_str());
    throw IoError("cannot write " + path + ": renaming the finished temporary file failed: " + std::strerror(err));
  }
}

// The same for text and binary streams: body writes into the stream; stream failures become IoError.
inline void write_stream_atomically(const std::string& path, const std::function<void(std::ostream& out)>& body) {
  write_atomically(path, [&](const std::string& temp) {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out)
      throw IoError("cannot create " + temp + " (for " + path + "; does the folder exist and is it writable?): " +
                    std::strerror(errno));
    body(out);
    out.flush();
    if (!out) throw IoError("writing " + path + " failed (disk full?)");
    out.close();
    if (out.fail()) throw IoError("closing " + path + " failed (disk full?)");
  });
}

// The same for content already in memory.
inline void write_bytes_atomically(const std::string& path, const std::string& bytes) {
  write_stream_atomically(path, [&](std::ostream& out) { out.write(bytes.data(), static_cast<std::streamsize>(bytes.size())); });
}

}  // namespace hf
