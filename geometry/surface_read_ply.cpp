// PLY: ascii, binary_little_endian, binary_big_endian. Reads x/y/z of "vertex" (any numeric type)
// and the "vertex_indices" / "vertex_index" list of "face" (any integer count and index type);
// every other element and property is skipped by its declared type.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

#include "geometry/surface_io_detail.hpp"
#include "src/common/text.hpp"

namespace hf::detail {

namespace {

enum class Scalar { i8, u8, i16, u16, i32, u32, f32, f64 };

bool scalar_of(std::string_view t, Scalar& out) {
  struct Name { const char* a; const char* b; Scalar s; };
  static const Name kNames[] = {{"char", "int8", Scalar::i8},     {"uchar", "uint8", Scalar::u8},
                                {"short", "int16", Scalar::i16},  {"ushort", "uint16", Scalar::u16},
                                {"int", "int32", Scalar::i32},    {"uint", "uint32", Scalar::u32},
                                {"float", "float32", Scalar::f32}, {"double", "float64", Scalar::f64}};
  for (const auto& n : kNames)
    if (t == n.a || t == n.b) {
      out = n.s;
      return true;
    }
  return false;
}

std::size_t size_of(Scalar s) {
  switch (s) {
    case Scalar::i8: case Scalar::u8: return 1;
    case Scalar::i16: case Scalar::u16: return 2;
    case Scalar::i32: case Scalar::u32: case Scalar::f32: return 4;
    case Scalar::f64: return 8;
  }
  return 1;
}

bool is_integer(Scalar s) { return s != Scalar::f32 && s != Scalar::f64; }

struct Property {
  std::string name;
  bool list = false;
  Scalar count_type = Scalar::u8;  // for lists
  Scalar type = Scalar::f32;       // value, or list item
};

struct Element {
  std::string name;
  long long count = 0;
  std::vector<Property> props;
  std::size_t header_line = 0;
};

enum class Encoding { ascii, little, big };

// Reads one binary scalar at `p` (bounds checked by the caller) as a double.
double load(const unsigned char* p, Scalar s, bool swap) {
  unsigned char b[8];
  std::size_t n = size_of(s);
  if (swap)
    for (std::size_t i = 0; i < n; ++i) b[i] = p[n - 1 - i];
  else
    std::memcpy(b, p, n);
  switch (s) {
    case Scalar::i8: { std::int8_t v; std::memcpy(&v, b, 1); return v; }
    case Scalar::u8: return b[0];
    case Scalar::i16: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
    case Scalar::u16: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
    case Scalar::i32: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
    case Scalar::u32: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
    case Scalar::f32: { float v; std::memcpy(&v, b, 4); return v; }
    case Scalar::f64: { double v; std::memcpy(&v, b, 8); return v; }
  }
  return 0;
}

struct Header {
  Encoding encoding = Encoding::ascii;
  std::vector<Element> elements;
  std::size_t body_offset = 0;  // first byte after "end_header\n"
  std::size_t body_line = 0;    // line number of the first body line (ascii)
};

Header parse_header(std::string_view b, const std::string& name) {
  Header h;
  std::size_t pos = 0, line_no = 0;
  bool have_format = false;
  auto next_line = [&]() -> std::string_view {
    if (pos >= b.size()) fail(name, "PLY header has no 'end_header'", at_line(line_no), "the file is truncated");
    const void* nl = std::memchr(b.data() + pos, '\n', b.size() - pos);
    if (!nl) fail(name, "PLY header has no 'end_header'", at_line(line_no + 1), "the file is truncated");
    std::size_t end = static_cast<std::size_t>(static_cast<const char*>(nl) - b.data());
    std::string_view line = b.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    for (char c : line)
      if (!is_text_byte(static_cast<unsigned char>(c)))
        fail(name, "binary or control byte in the PLY header", at_line(line_no), "the file is corrupt");
    return line;
  };
  auto words = [](std::string_view line) {
    std::vector<std::string_view> w;
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && is_space(line[i])) ++i;
      std::size_t s = i;
      while (i < line.size() && !is_space(line[i])) ++i;
      if (i > s) w.push_back(line.substr(s, i - s));
    }
    return w;
  };
  if (b.substr(0, 3) != "ply") fail(name, "not a PLY file: it must start with 'ply'", at_line(1));
  if (words(next_line()) != std::vector<std::string_view>{"ply"})
    fail(name, "not a PLY file: first line must be 'ply'", at_line(1));
  for (;;) {
    auto w = words(next_line());
    if (w.empty()) continue;
    const std::string where = at_line(line_no);
    if (w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") break;
    if (w[0] == "format") {
      if (w.size() < 2) fail(name, "PLY 'format' line without a format", where);
      if (w[1] == "ascii") h.encoding = Encoding::ascii;
      else if (w[1] == "binary_little_endian") h.encoding = Encoding::little;
      else if (w[1] == "binary_big_endian") h.encoding = Encoding::big;
      else
        fail(name, "unknown PLY format '" + std::string(w[1].substr(0, 40)) + "'", where,
             "use ascii, binary_little_endian or binary_big_endian");
      have_format = true;
    } else if (w[0] == "element") {
      long long n = 0;
      if (w.size() != 3 || !to_int64(w[2], n) || n < 0) fail(name, "malformed PLY 'element' line", where);
      h.elements.push_back({std::string(w[1]), n, {}, line_no});
    } else if (w[0] == "property") {
      if (h.elements.empty()) fail(name, "PLY 'property' before any 'element'", where);
      Property p;
      if (w.size() == 5 && w[1] == "list") {
        p.list = true;
        if (!scalar_of(w[2], p.count_type) || !scalar_of(w[3], p.type) || !is_integer(p.count_type))
          fail(name, "bad PLY list property types", where);
        p.name = std::string(w[4]);
      } else if (w.size() == 3) {
        if (!scalar_of(w[1], p.type)) fail(name, "unknown PLY property type '" + std::string(w[1].substr(0, 40)) + "'", where);
        p.name = std::string(w[2]);
      } else {
        fail(name, "malformed PLY 'property' line", where);
      }
      h.elements.back().props.push_back(p);
    } else {
      fail(name, "unknown PLY header keyword '" + std::string(w[0].substr(0, 40)) + "'", where);
    }
  }
  if (!have_format) fail(name, "PLY header has no 'format' line", at_line(line_no));
  h.body_offset = pos;
  h.body_line = line_no + 1;
  return h;
}

// What the reader keeps from the vertex and face elements.
struct Wanted {
  int x = -1, y = -1, z = -1;  // property slots of the vertex element
  int indices = -1;            // property slot of the face list
};

class BinaryBody {
 public:
  BinaryBody(std::string_view b, std::size_t offset, bool swap, const std::string& name)
      : p_(reinterpret_cast<const unsigned char*>(b.data())), size_(b.size()), pos_(offset), swap_(swap), name_(name) {}

  double scalar(Scalar s, const char* what, long long item) {
    std::size_t n = size_of(s);
    if (pos_ + n > size_) truncated(what, item);
    double v = load(p_ + pos_, s, swap_);
    pos_ += n;
    return v;
  }

  void skip(std::size_t n, const char* what, long long item) {
    if (n > size_ - pos_) truncated(what, item);
    pos_ += n;
  }

  std::size_t pos() const { return pos_; }

 private:
  [[noreturn]] void truncated(const char* what, long long item) {
    fail(name_, std::string("file ends inside ") + what + " " + std::to_string(item), at_byte(pos_),
         "the file is truncated");
  }
  const unsigned char* p_;
  std::size_t size_, pos_;
  bool swap_;
  const std::string& name_;
};

}  // namespace

SurfaceMesh parse_ply(std::string_view b, const std::string& name, PolygonLog& polygons) {
  Header h = parse_header(b, name);
  SurfaceMesh s;
  // A record takes at least one byte (binary) or two (ascii): larger counts cannot be real.
  for (const auto& e : h.elements)
    if (e.count > static_cast<long long>(b.size() - h.body_offset) + 1)
      fail(name, "element '" + e.name + "' claims " + std::to_string(e.count) + " records, more than the file can hold",
           at_line(e.header_line), "the file is truncated or its header corrupt");

  std::vector<Wanted> wanted(h.elements.size());
  bool have_vertex = false;
  for (std::size_t ei = 0; ei < h.elements.size(); ++ei) {
    const Element& e = h.elements[ei];
    Wanted& w = wanted[ei];
    for (std::size_t pi = 0; pi < e.props.size(); ++pi) {
      const Property& p = e.props[pi];
      if (e.name == "vertex" && !p.list) {
        if (p.name == "x") w.x = static_cast<int>(pi);
        if (p.name == "y") w.y = static_cast<int>(pi);
        if (p.name == "z") w.z = static_cast<int>(pi);
      }
      if (e.name == "face" && (p.name == "vertex_indices" || p.name == "vertex_index")) {
        if (!p.list || !is_integer(p.type))
          fail(name, "face property '" + p.name + "' must be a list of integers", at_line(e.header_line));
        w.indices = static_cast<int>(pi);
      }
    }
    if (e.name == "vertex") {
      if (have_vertex) fail(name, "more than one 'vertex' element", at_line(e.header_line));
      have_vertex = true;
      if (w.x < 0 || w.y < 0 || w.z < 0)
        fail(name, "'vertex' element lacks an x, y or z property", at_line(e.header_line));
    }
    if (e.name == "face" && w.indices < 0)
      fail(name, "'face' element has no 'vertex_indices' list", at_line(e.header_line));
  }

  // Face indices are checked once every vertex is known (the vertex element may come later).
  long long max_index = -1, max_index_face = -1;
  std::vector<int> poly;
  auto add_face = [&](long long f) {
    if (poly.size() < 3)
      fail(name, "face with " + std::to_string(poly.size()) + " vertices (need 3)", "face " + std::to_string(f));
    add_polygon(poly.data(), poly.size(), s.triangles, polygons);
  };
  // Range first: converting a double outside long long's range (or NaN) is undefined behaviour
  // (fuzz_surface: a list length of 8.9e94).
  auto number = [](double v) { return std::abs(v) < 1e15 ? std::to_string(static_cast<long long>(v)) : fmt(v); };
  auto take_index = [&](double v, long long f) {
    if (!(v >= 0 && v <= std::numeric_limits<int>::max()))
      fail(name, "vertex index " + number(v) + " out of range", "face " + std::to_string(f));
    long long id = static_cast<long long>(v);
    if (id > max_index) {
      max_index = id;
      max_index_face = f;
    }
    poly.push_back(static_cast<int>(id));
  };

  if (h.encoding == Encoding::ascii) {
    LineScanner sc(b.substr(h.body_offset), name, /*hash_comments=*/false);
    std::size_t line_base = h.body_line - 1;
    // Records are whitespace-separated values; line breaks are only conventional.
    std::string_view tok;
    auto next_value = [&](const char* what, long long item) -> double {
      for (;;) {
        tok = sc.token();
        if (!tok.empty()) break;
        if (!sc.next_line())
          fail(name, std::string("file ends inside ") + what + " " + std::to_string(item), "the end",
               "the file is truncated");
      }
      double v = 0;
      if (!to_double(tok, v))
        fail(name, "expected a number in " + std::string(what) + " " + std::to_string(item) + ", found '" +
                       std::string(tok.substr(0, 40)) + "'",
             at_line(line_base + sc.line_no()));
      return v;
    };
    for (std::size_t ei = 0; ei < h.elements.size(); ++ei) {
      const Element& e = h.elements[ei];
      const Wanted& w = wanted[ei];
      const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
      const char* what = is_vertex ? "vertex" : is_face ? "face" : "element record";
      if (is_vertex) s.vertices.reserve(static_cast<std::size_t>(e.count));
      for (long long r = 0; r < e.count; ++r) {
        Vec3 p(0, 0, 0);
        for (std::size_t pi = 0; pi < e.props.size(); ++pi) {
          const Property& pr = e.props[pi];
          if (pr.list) {
            double c = next_value(what, r);
            if (!(c >= 0 && c <= 1e9) || c != std::floor(c))
              fail(name, "bad list length in " + std::string(what) + " " + std::to_string(r),
                   at_line(line_base + sc.line_no()));
            const bool keep = is_face && static_cast<int>(pi) == w.indices;
            if (keep) poly.clear();
            for (long long k = 0; k < static_cast<long long>(c); ++k) {
              double v = next_value(what, r);
              if (keep) {
                if (!std::isfinite(v) || v != std::floor(v))
                  fail(name, "non-integer vertex index", at_line(line_base + sc.line_no()));
                take_index(v, r);
              }
            }
            if (keep) add_face(r);
          } else {
            double v = next_value(what, r);
            if (is_vertex) {
              if (static_cast<int>(pi) == w.x) p.x() = v;
              if (static_cast<int>(pi) == w.y) p.y() = v;
              if (static_cast<int>(pi) == w.z) p.z() = v;
            }
          }
        }
        if (is_vertex) s.vertices.push_back(p);
      }
    }
  } else {
    const bool swap = h.encoding == Encoding::big;  // hosts are little-endian
    BinaryBody body(b, h.body_offset, swap, name);
    for (std::size_t ei = 0; ei < h.elements.size(); ++ei) {
      const Element& e = h.elements[ei];
      const Wanted& w = wanted[ei];
      const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
      const char* what = is_vertex ? "vertex" : is_face ? "face" : "element record";
      bool fixed = true;
      std::size_t record_size = 0;
      for (const auto& pr : e.props) {
        fixed = fixed && !pr.list;
        record_size += size_of(pr.type);
      }
      if (!is_vertex && !is_face && fixed) {
        for (long long r = 0; r < e.count; ++r) body.skip(record_size, what, r);
        continue;
      }
      if (is_vertex) s.vertices.reserve(static_cast<std::size_t>(e.count));
      if (is_face) s.triangles.reserve(static_cast<std::size_t>(e.count));
      for (long long r = 0; r < e.count; ++r) {
        Vec3 p(0, 0, 0);
        for (std::size_t pi = 0; pi < e.props.size(); ++pi) {
          const Property& pr = e.props[pi];
          if (pr.list) {
            double c = body.scalar(pr.count_type, what, r);
            if (!(c >= 0 && c <= 1e9) || c != std::floor(c))
              fail(name, "bad list length " + number(c), at_byte(body.pos()));
            const long long n = static_cast<long long>(c);
            if (is_face && static_cast<int>(pi) == w.indices) {
              poly.clear();
              for (long long k = 0; k < n; ++k) take_index(body.scalar(pr.type, what, r), r);
              add_face(r);
            } else {
              body.skip(static_cast<std::size_t>(n) * size_of(pr.type), what, r);
            }
          } else if (is_vertex && (static_cast<int>(pi) == w.x || static_cast<int>(pi) == w.y ||
                                   static_cast<int>(pi) == w.z)) {
            double v = body.scalar(pr.type, what, r);
            if (static_cast<int>(pi) == w.x) p.x() = v;
            if (static_cast<int>(pi) == w.y) p.y() = v;
            if (static_cast<int>(pi) == w.z) p.z() = v;
          } else {
            body.skip(size_of(pr.type), what, r);
          }
        }
        if (is_vertex) s.vertices.push_back(p);
      }
    }
  }
  if (max_index >= static_cast<long long>(s.vertices.size()))
    fail(name,
         "vertex index " + std::to_string(max_index) + " out of range (the file has " +
             std::to_string(s.vertices.size()) + " vertices)",
         "face " + std::to_string(max_index_face));
  return s;
}

}  // namespace hf::detail
