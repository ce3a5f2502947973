// Format dispatch, whole-file reading, writing (atomically: src/common/atomic_file.hpp) and vertex welding.
#include "geometry/surface_io.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <unordered_map>

#include "geometry/surface_io_detail.hpp"
#include "src/common/atomic_file.hpp"
#include "src/common/input_file.hpp"
#include "src/common/text.hpp"

namespace hf {

namespace {

std::string lower_extension(const std::string& path) {
  auto slash = path.find_last_of('/');
  auto dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return {};
  std::string ext = path.substr(dot + 1);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// The file's bytes: a read-only memory map for regular files (no zero-fill, no copy), a plain
// read for anything else (pipes, empty files).
class FileBytes {
 public:
  explicit FileBytes(const std::string& path) {
    require_input_file(path, "surface file");  // missing, a folder, a device: bad input
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0)
      throw InputError(path, std::string("cannot open for reading: ") + std::strerror(errno), {},
                       "check the path and the file's permissions");
    struct stat st {};
    if (::fstat(fd_, &st) == 0 && S_ISDIR(st.st_mode)) {
      ::close(fd_);
      throw InputError(path, "is a directory, not a surface file");
    }
    if (::fstat(fd_, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
      void* p = ::mmap(nullptr, static_cast<std::size_t>(st.st_size), PROT_READ, MAP_PRIVATE, fd_, 0);
      if (p != MAP_FAILED) {
        map_ = p;
        size_ = static_cast<std::size_t>(st.st_size);
        ::madvise(p, size_, MADV_SEQUENTIAL);
        return;
      }
    }
    char buf[1 << 16];
    for (;;) {
      ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        int err = errno;
        ::close(fd_);
        throw InputError(path, std::string("read failed: ") + std::strerror(err), detail::at_byte(copy_.size()));
      }
      if (n == 0) break;
      copy_.append(buf, static_cast<std::size_t>(n));
      if (copy_.size() > kMaxStreamedInputBytes) {
        ::close(fd_);
        fd_ = -1;
        throw InputError(path, "not a regular file and longer than " +
                                   std::to_string(kMaxStreamedInputBytes >> 20) + " MiB; refused");
      }
    }
  }
  ~FileBytes() {
    if (map_) ::munmap(map_, size_);
    if (fd_ >= 0) ::close(fd_);
  }
  FileBytes(const FileBytes&) = delete;
  FileBytes& operator=(const FileBytes&) = delete;

  std::string_view bytes() const {
    return map_ ? std::string_view(static_cast<const char*>(map_), size_) : std::string_view(copy_);
  }

 private:
  int fd_ = -1;
  void* map_ = nullptr;
  std::size_t size_ = 0;
  std::string copy_;
};

// Numbers printed in their shortest form that reads back to the same double.
void append_number(std::string& out, double v) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

void append_int(std::string& out, long long v) {
  char buf[24];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

std::string text_obj(const SurfaceMesh& s) {
  std::string out = "# written by hexforge\n";
  out.reserve(s.vertices.size() * 40 + s.triangles.size() * 24);
  for (const auto& v : s.vertices) {
    out += "v ";
    append_number(out, v.x());
    out += ' ';
    append_number(out, v.y());
    out += ' ';
    append_number(out, v.z());
    out += '\n';
  }
  for (const auto& t : s.triangles) {
    out += 'f';
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      append_int(out, static_cast<long long>(t[k]) + 1);
    }
    out += '\n';
  }
  return out;
}

void append_vertices_and_faces(std::string& out, const SurfaceMesh& s) {
  for (const auto& v : s.vertices) {
    append_number(out, v.x());
    out += ' ';
    append_number(out, v.y());
    out += ' ';
    append_number(out, v.z());
    out += '\n';
  }
  for (const auto& t : s.triangles) {
    out += '3';
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      append_int(out, t[k]);
    }
    out += '\n';
  }
}

std::string text_off(const SurfaceMesh& s) {
  std::string out = "OFF\n# written by hexforge\n";
  append_int(out, static_cast<long long>(s.vertices.size()));
  out += ' ';
  append_int(out, static_cast<long long>(s.triangles.size()));
  out += " 0\n";
  append_vertices_and_faces(out, s);
  return out;
}

std::string text_ply(const SurfaceMesh& s) {
  std::string out = "ply\nformat ascii 1.0\ncomment written by hexforge\nelement vertex ";
  append_int(out, static_cast<long long>(s.vertices.size()));
  out += "\nproperty double x\nproperty double y\nproperty double z\nelement face ";
  append_int(out, static_cast<long long>(s.triangles.size()));
  out += "\nproperty list uchar int vertex_indices\nend_header\n";
  append_vertices_and_faces(out, s);
  return out;
}

void put_f32(std::string& out, double v) {
  float f = static_cast<float>(v);
  char b[4];
  std::memcpy(b, &f, 4);  // STL is little-endian, as is every platform we build on
  out.append(b, 4);
}

std::string bytes_stl(const SurfaceMesh& s) {
  std::string out;
  out.reserve(84 + 50 * s.triangles.size());
  // The header must not start with "solid": readers would take the file for ASCII.
  std::string header = "binary STL written by hexforge";
  header.resize(80, ' ');
  out += header;
  if (s.triangles.size() > std::numeric_limits<std::uint32_t>::max())
    throw InputError(s.source, "too many triangles for binary STL");
  std::uint32_t n = static_cast<std::uint32_t>(s.triangles.size());
  char nb[4];
  std::memcpy(nb, &n, 4);
  out.append(nb, 4);
  for (const auto& t : s.triangles) {
    const Vec3& a = s.vertices.at(static_cast<std::size_t>(t[0]));
    const Vec3& b = s.vertices.at(static_cast<std::size_t>(t[1]));
    const Vec3& c = s.vertices.at(static_cast<std::size_t>(t[2]));
    Vec3 nrm = (b - a).cross(c - a);
    double len = nrm.norm();
    if (len > 0 && std::isfinite(len)) nrm /= len; else nrm.setZero();
    for (int k = 0; k < 3; ++k) put_f32(out, nrm[k]);
    for (const Vec3* p : {&a, &b, &c})
      for (int k = 0; k < 3; ++k) put_f32(out, (*p)[k]);
    out.append(2, '\0');
  }
  return out;
}

void check_options(const ReadOptions& opts) {
  if (!(opts.weld_tolerance_world >= 0.0) || !std::isfinite(opts.weld_tolerance_world))
    throw OptionError("weld_tolerance_world", "must be a finite number >= 0, got " +
                                                  fmt(opts.weld_tolerance_world));
}

struct CellKey {
  long long x, y, z;
  bool operator==(const CellKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct CellHash {
  std::size_t operator()(const CellKey& k) const {
    std::uint64_t h = static_cast<std::uint64_t>(k.x) * 0x9E3779B97F4A7C15ULL;
    h ^= static_cast<std::uint64_t>(k.y) * 0xC2B2AE3D27D4EB4FULL + (h << 6) + (h >> 2);
    h ^= static_cast<std::uint64_t>(k.z) * 0x165667B19E3779F9ULL + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h ^ (h >> 31));
  }
};

}  // namespace

const char* to_string(SurfaceFormat format) {
  switch (format) {
    case SurfaceFormat::stl: return "stl";
    case SurfaceFormat::obj: return "obj";
    case SurfaceFormat::off: return "off";
    case SurfaceFormat::ply: return "ply";
  }
  return "?";
}

const char* to_string(PolygonTriangulation method) {
  switch (method) {
    case PolygonTriangulation::fan: return "fan";
    case PolygonTriangulation::ear_clip_concave: return "ear_clip_concave";
  }
  return "?";
}

PolygonTriangulation parse_polygon_triangulation(std::string_view name) {
  for (auto m : {PolygonTriangulation::fan, PolygonTriangulation::ear_clip_concave})
    if (name == to_string(m)) return m;
  throw OptionError("polygons", "unknown triangulation '" + std::string(name) + "'; valid names: fan, ear_clip_concave");
}

SurfaceFormat surface_format_of(const std::string& path) {
  std::string ext = lower_extension(path);
  if (ext == "stl") return SurfaceFormat::stl;
  if (ext == "obj") return SurfaceFormat::obj;
  if (ext == "off") return SurfaceFormat::off;
  if (ext == "ply") return SurfaceFormat::ply;
  throw InputError(path, ext.empty() ? "file name has no extension" : "unknown surface file extension '." + ext + "'",
                   {}, "use one of .stl .obj .off .ply (case-insensitive)");
}

SurfaceMesh parse_surface(std::string_view bytes, SurfaceFormat format, const std::string& name,
                          const ReadOptions& opts) {
  check_options(opts);
  // Windows tools sometimes start text files with a UTF-8 byte-order mark.
  if ((format == SurfaceFormat::obj || format == SurfaceFormat::off) && bytes.substr(0, 3) == "\xEF\xBB\xBF")
    bytes.remove_prefix(3);
  SurfaceMesh s;
  detail::PolygonLog polygons;
  switch (format) {
    case SurfaceFormat::stl: s = detail::parse_stl(bytes, name, polygons); break;
    case SurfaceFormat::obj: s = detail::parse_obj(bytes, name, polygons); break;
    case SurfaceFormat::off: s = detail::parse_off(bytes, name, polygons); break;
    case SurfaceFormat::ply: s = detail::parse_ply(bytes, name, polygons); break;
  }
  if (opts.polygons == PolygonTriangulation::ear_clip_concave) detail::retriangulate_concave(s, polygons);
  s.source = name;
  if (opts.weld_tolerance_world > 0) weld_vertices(s, opts.weld_tolerance_world);
  return s;
}

SurfaceMesh read_surface(const std::string& path, const ReadOptions& opts) {
  check_options(opts);
  SurfaceFormat format = surface_format_of(path);
  FileBytes file(path);
  return parse_surface(file.bytes(), format, path, opts);
}

void write_surface(const std::string& path, const SurfaceMesh& surface) {
  SurfaceFormat format = surface_format_of(path);
  const long long nv = static_cast<long long>(surface.vertices.size());
  for (std::size_t i = 0; i < surface.triangles.size(); ++i)
    for (int id : surface.triangles[i])
      if (id < 0 || id >= nv)
        throw InvariantError("write_surface(" + path + "): triangle " + std::to_string(i) + " references vertex " +
                             std::to_string(id) + " of " + std::to_string(nv));
  switch (format) {
    case SurfaceFormat::stl: write_bytes_atomically(path, bytes_stl(surface)); break;
    case SurfaceFormat::obj: write_bytes_atomically(path, text_obj(surface)); break;
    case SurfaceFormat::off: write_bytes_atomically(path, text_off(surface)); break;
    case SurfaceFormat::ply: write_bytes_atomically(path, text_ply(surface)); break;
  }
}

std::size_t weld_vertices(SurfaceMesh& surface, double tolerance_world) {
  if (!(tolerance_world >= 0.0) || !std::isfinite(tolerance_world))
    throw OptionError("weld_tolerance_world", "must be a finite number >= 0");
  const std::size_t n = surface.vertices.size();
  std::vector<int> remap(n, -1);
  std::vector<Vec3> kept;
  kept.reserve(n);
  if (tolerance_world == 0.0) {
    detail::ExactWelder welder(n);
    std::vector<int> kept_of_welded;  // welder id -> index in `kept`
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3& p = surface.vertices[i];
      if (!p.allFinite()) {
        remap[i] = static_cast<int>(kept.size());
        kept.push_back(p);
        continue;
      }
      const int w = welder.add(p.x(), p.y(), p.z());
      if (w == static_cast<int>(kept_of_welded.size())) {
        kept_of_welded.push_back(static_cast<int>(kept.size()));
        kept.push_back(p);
      }
      remap[i] = kept_of_welded[static_cast<std::size_t>(w)];
    }
  } else {
    // Cells of edge `tolerance`: a vertex within tolerance lies in one of the 27 cells around it.
    const double inv = 1.0 / tolerance_world;
    const double limit = 4.0e18;  // beyond this a cell index would overflow: such vertices stay alone
    std::unordered_map<CellKey, std::vector<int>, CellHash> cells;
    cells.reserve(n);
    const double tol2 = tolerance_world * tolerance_world;
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3& p = surface.vertices[i];
      Vec3 q = p * inv;
      bool hashable = p.allFinite() && q.cwiseAbs().maxCoeff() < limit;
      if (!hashable) {
        remap[i] = static_cast<int>(kept.size());
        kept.push_back(p);
        continue;
      }
      CellKey c{static_cast<long long>(std::floor(q.x())), static_cast<long long>(std::floor(q.y())),
                static_cast<long long>(std::floor(q.z()))};
      int best = -1;
      for (long long dx = -1; dx <= 1; ++dx)
        for (long long dy = -1; dy <= 1; ++dy)
          for (long long dz = -1; dz <= 1; ++dz) {
            auto it = cells.find({c.x + dx, c.y + dy, c.z + dz});
            if (it == cells.end()) continue;
            for (int k : it->second)
              if ((kept[static_cast<std::size_t>(k)] - p).squaredNorm() <= tol2 && (best < 0 || k < best)) best = k;
          }
      if (best < 0) {
        best = static_cast<int>(kept.size());
        kept.push_back(p);
        cells[c].push_back(best);
      }
      remap[i] = best;
    }
  }
  for (auto& t : surface.triangles)
    for (int& id : t)
      if (id >= 0 && static_cast<std::size_t>(id) < n) id = remap[static_cast<std::size_t>(id)];
  std::size_t removed = n - kept.size();
  surface.vertices = std::move(kept);
  return removed;
}

}  // namespace hf
