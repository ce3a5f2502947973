// STL, ASCII and binary. STL stores three corners per facet, so corners with bit-identical
// coordinates are always merged into shared vertices.
#include <cctype>
#include <cstdint>
#include <cstring>

#include "geometry/surface_io_detail.hpp"

namespace hf::detail {

namespace {

bool starts_with_solid(std::string_view b) {
  if (b.size() < 5) return false;
  static const char kSolid[] = "solid";
  for (int i = 0; i < 5; ++i)
    if (std::tolower(static_cast<unsigned char>(b[static_cast<std::size_t>(i)])) != kSolid[i]) return false;
  return true;
}

// Many binary exporters write "solid ..." into the 80-byte header, so the header proves nothing.
// A real ASCII STL is all text and has a facet (or is an empty solid) near its start.
bool looks_like_ascii_stl(std::string_view b) {
  std::string_view head = b.substr(0, 4096);
  for (char c : head)
    if (!is_text_byte(static_cast<unsigned char>(c))) return false;
  std::string lower(head);
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return lower.find("facet") != std::string::npos || lower.find("endsolid") != std::string::npos;
}

float read_f32(const char* p) {
  float f;
  std::memcpy(&f, p, 4);
  return f;
}

SurfaceMesh parse_binary(std::string_view b, std::uint64_t n) {
  SurfaceMesh s;
  s.triangles.resize(static_cast<std::size_t>(n));
  ExactWelderT<float> welder(static_cast<std::size_t>(n / 2 + 16));
  const char* p = b.data() + 84;
  for (std::uint64_t i = 0; i < n; ++i, p += 50) {
    Triangle& t = s.triangles[static_cast<std::size_t>(i)];
    for (int k = 0; k < 3; ++k) {
      const char* q = p + 12 + 12 * k;
      t[static_cast<std::size_t>(k)] = welder.add(read_f32(q), read_f32(q + 4), read_f32(q + 8));
    }
  }
  s.vertices = welder.take_vertices();
  return s;
}

// Token stream over the whole file (ASCII STL does not care about line breaks).
class Tokens {
 public:
  Tokens(std::string_view b, const std::string& name) : b_(b), name_(name) {}

  std::string_view next() {
    while (pos_ < b_.size()) {
      char c = b_[pos_];
      if (c == '\n') {
        ++line_;
      } else if (!is_space(c)) {
        if (!is_text_byte(static_cast<unsigned char>(c)))
          fail(name_, "binary or control byte in an ASCII STL file", at_line(line_),
               "the file may be a binary STL whose size does not match its triangle count");
        break;
      }
      ++pos_;
    }
    std::size_t start = pos_;
    while (pos_ < b_.size() && !is_space(b_[pos_]) && b_[pos_] != '\n') ++pos_;
    return b_.substr(start, pos_ - start);
  }

  // Skips the rest of the current line (the solid's name).
  void skip_line() {
    while (pos_ < b_.size() && b_[pos_] != '\n') ++pos_;
  }

  void expect(std::string_view word) {
    auto t = next();
    if (!equal_nocase(t, word))
      fail(name_, "expected '" + std::string(word) + "', found " + quote(t), at_line(line_),
           t.empty() ? "the file is truncated" : std::string());
  }

  double number(const char* what) {
    auto t = next();
    double v = 0;
    if (!to_double(t, v)) fail(name_, std::string("expected a number for ") + what + ", found " + quote(t), at_line(line_));
    return v;
  }

  static bool equal_nocase(std::string_view a, std::string_view b) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i)
      if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
    return true;
  }

  static std::string quote(std::string_view t) {
    return t.empty() ? std::string("end of file") : "'" + std::string(t.substr(0, 40)) + "'";
  }

  std::size_t line() const { return line_; }

 private:
  std::string_view b_;
  const std::string& name_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1;
};

SurfaceMesh parse_ascii(std::string_view b, const std::string& name, PolygonLog& polygons) {
  SurfaceMesh s;
  ExactWelder welder(b.size() / 120 + 16);
  Tokens tk(b, name);
  std::vector<int> loop;
  std::string_view t = tk.next();
  if (!Tokens::equal_nocase(t, "solid")) fail(name, "ASCII STL must start with 'solid'", at_line(tk.line()));
  for (;;) {
    tk.skip_line();  // solid name
    for (;;) {
      t = tk.next();
      if (Tokens::equal_nocase(t, "endsolid")) {
        tk.skip_line();
        break;
      }
      if (!Tokens::equal_nocase(t, "facet"))
        fail(name, "expected 'facet' or 'endsolid', found " + Tokens::quote(t), at_line(tk.line()),
             t.empty() ? "the file is truncated" : std::string());
      tk.expect("normal");
      for (int k = 0; k < 3; ++k) tk.number("facet normal");
      tk.expect("outer");
      tk.expect("loop");
      loop.clear();
      std::size_t loop_line = tk.line();
      for (;;) {
        t = tk.next();
        if (Tokens::equal_nocase(t, "endloop")) break;
        if (!Tokens::equal_nocase(t, "vertex"))
          fail(name, "expected 'vertex' or 'endloop', found " + Tokens::quote(t), at_line(tk.line()),
               t.empty() ? "the file is truncated" : std::string());
        double x = tk.number("vertex x");
        double y = tk.number("vertex y");
        double z = tk.number("vertex z");
        loop.push_back(welder.add(x, y, z));
      }
      if (loop.size() < 3)
        fail(name, "facet loop with " + std::to_string(loop.size()) + " vertices (need 3)", at_line(loop_line));
      add_polygon(loop.data(), loop.size(), s.triangles, polygons);
      tk.expect("endfacet");
    }
    t = tk.next();
    if (t.empty()) break;
    if (!Tokens::equal_nocase(t, "solid"))
      fail(name, "unexpected " + Tokens::quote(t) + " after 'endsolid'", at_line(tk.line()));
  }
  s.vertices = welder.take_vertices();
  return s;
}

}  // namespace

SurfaceMesh parse_stl(std::string_view b, const std::string& name, PolygonLog& polygons) {
  const bool solid = starts_with_solid(b);
  if (b.size() >= 84) {
    std::uint32_t n32;
    std::memcpy(&n32, b.data() + 80, 4);
    const std::uint64_t n = n32;
    const bool size_matches = 84 + 50 * n == b.size();
    if (size_matches && !(solid && looks_like_ascii_stl(b))) return parse_binary(b, n);
    if (!solid) {
      fail(name,
           "binary STL declares " + std::to_string(n) + " triangles (" + std::to_string(84 + 50 * n) +
               " bytes) but the file has " + std::to_string(b.size()) + " bytes",
           at_byte(80), 84 + 50 * n > b.size() ? "the file is truncated" : "the file is corrupt or not an STL");
    }
  } else if (!solid) {
    fail(name, "file too short for a binary STL (" + std::to_string(b.size()) + " bytes, the header alone is 84)",
         at_byte(b.size()), "the file is truncated or empty");
  }
  return parse_ascii(b, name, polygons);
}

}  // namespace hf::detail
