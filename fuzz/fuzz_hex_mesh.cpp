// libFuzzer target for the hex-mesh readers (VTU, Abaqus .inp): the first byte picks the format,
// the rest is the file (written to a temporary file: the readers take paths). A reader may only
// return a mesh or throw hf::Error; anything else is a bug.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "src/common/errors.hpp"
#include "src/mesh_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const std::string base = "/tmp/hexforge_fuzz_" + std::to_string(::getpid());
  const std::string path = base + ((data[0] & 1) ? ".inp" : ".vtu");
  if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data + 1, 1, size - 1, f);
    std::fclose(f);
  } else {
    return 0;
  }
  try {
    const hf::HexMesh m = hf::read_hex_mesh(path);
    for (const auto& h : m.hexes)
      for (int v : h)
        if (v < 0 || v >= m.node_count()) __builtin_trap();
  } catch (const hf::Error&) {
  }
  return 0;
}
