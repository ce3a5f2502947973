#pragma once
// Internals shared by the surface readers (not part of the public API): a byte cursor over a text
// file with line numbers, a hand-written number parser on top of std::from_chars, and the exact
// coordinate welder STL needs. Every reader throws InputError through fail().
#include <array>
#include <charconv>
#include <cstdlib>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "geometry/surface_mesh.hpp"
#include "src/common/errors.hpp"

namespace hf::detail {

[[noreturn]] inline void fail(const std::string& file, const std::string& what, const std::string& where,
                              const std::string& hint = {}) {
  throw InputError(file, what, where, hint);
}

inline std::string at_line(std::size_t line) { return "line " + std::to_string(line); }
inline std::string at_byte(std::size_t offset) { return "byte offset " + std::to_string(offset); }

inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

// Text files must not hold NULs or other control bytes: that is how binary garbage is caught early.
inline bool is_text_byte(unsigned char c) { return c >= 0x20 || c == '\t' || c == '\r' || c == '\f' || c == '\v' || c == '\n'; }

// Parses a double from the front of `s` (a leading '+' is accepted, which from_chars is not).
// Returns the number of characters consumed, 0 if none form a number.
inline std::size_t parse_double(std::string_view s, double& out) {
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (b != e && *b == '+') ++b;
  auto r = std::from_chars(b, e, out, std::chars_format::general);
  if (r.ec == std::errc::result_out_of_range) {
    // Denormal or huge literal: from_chars leaves `out` unspecified; strtod gives the rounded value.
    std::string tmp(b, r.ptr);
    out = std::strtod(tmp.c_str(), nullptr);
    return static_cast<std::size_t>(r.ptr - s.data());
  }
  if (r.ec != std::errc()) return 0;
  return static_cast<std::size_t>(r.ptr - s.data());
}

inline std::size_t parse_int64(std::string_view s, long long& out) {
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (b != e && *b == '+' && b + 1 != e && *(b + 1) != '-') ++b;
  auto r = std::from_chars(b, e, out);
  if (r.ec != std::errc()) return 0;
  return static_cast<std::size_t>(r.ptr - s.data());
}

// Whole-token conversions: the token must be exactly one number.
inline bool to_double(std::string_view tok, double& out) {
  return !tok.empty() && parse_double(tok, out) == tok.size();
}
inline bool to_int64(std::string_view tok, long long& out) {
  return !tok.empty() && parse_int64(tok, out) == tok.size();
}

// Iterates over the lines of a text buffer, then over whitespace-separated tokens of one line.
// A '#' starts a comment to the end of the line when `hash_comments` is set.
class LineScanner {
 public:
  LineScanner(std::string_view text, const std::string& file, bool hash_comments)
      : text_(text), file_(file), hash_comments_(hash_comments) {}

  // Moves to the next line; false at the end of the buffer.
  bool next_line() {
    if (pos_ >= text_.size()) return false;
    const char* base = text_.data();
    const void* nl = std::memchr(base + pos_, '\n', text_.size() - pos_);
    std::size_t end = nl ? static_cast<std::size_t>(static_cast<const char*>(nl) - base) : text_.size();
    line_ = text_.substr(pos_, end - pos_);
    pos_ = end + 1;
    ++line_no_;
    for (char c : line_) {
      if (!is_text_byte(static_cast<unsigned char>(c)))
        fail(file_, "binary or control byte in a text file", at_line(line_no_),
             "check that the file is not corrupt and its extension matches its format");
    }
    if (hash_comments_) {
      auto h = line_.find('#');
      if (h != std::string_view::npos) line_ = line_.substr(0, h);
    }
    cursor_ = 0;
    return true;
  }

  // Next token on the current line; empty when the line has no more.
  std::string_view token() {
    while (cursor_ < line_.size() && is_space(line_[cursor_])) ++cursor_;
    std::size_t b = cursor_;
    while (cursor_ < line_.size() && !is_space(line_[cursor_])) ++cursor_;
    return line_.substr(b, cursor_ - b);
  }

  bool line_blank() {
    std::size_t save = cursor_;
    bool blank = token().empty();
    cursor_ = save;
    return blank;
  }

  // Remaining text of the line, with leading blanks removed.
  std::string_view rest() {
    while (cursor_ < line_.size() && is_space(line_[cursor_])) ++cursor_;
    return line_.substr(cursor_);
  }

  double number(const char* what) {
    auto t = token();
    double v = 0;
    if (t.empty()) fail(file_, std::string("missing ") + what, at_line(line_no_));
    if (!to_double(t, v))
      fail(file_, std::string("expected a number for ") + what + ", found '" + std::string(t.substr(0, 40)) + "'",
           at_line(line_no_));
    return v;
  }

  long long integer(const char* what) {
    auto t = token();
    long long v = 0;
    if (t.empty()) fail(file_, std::string("missing ") + what, at_line(line_no_));
    if (!to_int64(t, v))
      fail(file_, std::string("expected an integer for ") + what + ", found '" + std::string(t.substr(0, 40)) + "'",
           at_line(line_no_));
    return v;
  }

  std::size_t line_no() const { return line_no_; }
  std::string where() const { return at_line(line_no_); }
  const std::string& file() const { return file_; }

 private:
  std::string_view text_;
  const std::string& file_;
  bool hash_comments_;
  std::size_t pos_ = 0;
  std::string_view line_;
  std::size_t cursor_ = 0;
  std::size_t line_no_ = 0;
};

// Merges vertices with bit-identical coordinates (after -0 -> +0), in first-seen order.
// Open addressing: STL's 3 corners per triangle make a node-based map the bottleneck. Real is
// float for binary STL (half the key bytes, so fewer cache misses) and double otherwise.
template <class Real>
class ExactWelderT {
  using Bits = std::conditional_t<sizeof(Real) == 4, std::uint32_t, std::uint64_t>;

 public:
  explicit ExactWelderT(std::size_t expected_points) {
    std::size_t cap = 16;
    while (cap < 2 * expected_points) cap <<= 1;
    slots_.assign(cap, -1);
    points_.reserve(expected_points);
  }

  int add(Real x, Real y, Real z) {
    if (x == 0) x = 0;  // folds -0 into +0
    if (y == 0) y = 0;
    if (z == 0) z = 0;
    Bits bx, by, bz;
    std::memcpy(&bx, &x, sizeof(Real));
    std::memcpy(&by, &y, sizeof(Real));
    std::memcpy(&bz, &z, sizeof(Real));
    std::size_t mask = slots_.size() - 1;
    for (std::size_t i = hash3(bx, by, bz) & mask;; i = (i + 1) & mask) {
      int id = slots_[i];
      if (id < 0) {
        id = static_cast<int>(points_.size());
        slots_[i] = id;
        points_.push_back({bx, by, bz});
        if (2 * points_.size() > slots_.size()) grow();
        return id;
      }
      const auto& p = points_[static_cast<std::size_t>(id)];
      if (p[0] == bx && p[1] == by && p[2] == bz) return id;
    }
  }

  std::vector<Vec3> take_vertices() const {
    std::vector<Vec3> out;
    out.reserve(points_.size());
    for (const auto& p : points_) {
      Real c[3];
      std::memcpy(c, p.data(), sizeof c);
      out.emplace_back(c[0], c[1], c[2]);
    }
    return out;
  }

 private:
  static std::size_t hash3(std::uint64_t x, std::uint64_t y, std::uint64_t z) {
    std::uint64_t h = x * 0x9E3779B97F4A7C15ULL;
    h ^= (y + 0x632BE59BD9B4E019ULL + (h << 6) + (h >> 2)) * 0xC2B2AE3D27D4EB4FULL;
    h ^= (z + 0x165667B19E3779F9ULL + (h << 6) + (h >> 2)) * 0x94D049BB133111EBULL;
    h ^= h >> 29;
    return static_cast<std::size_t>(h);
  }

  void grow() {
    std::vector<int> old;
    old.swap(slots_);
    slots_.assign(old.size() * 2, -1);
    std::size_t mask = slots_.size() - 1;
    for (int id : old) {
      if (id < 0) continue;
      const auto& p = points_[static_cast<std::size_t>(id)];
      std::size_t i = hash3(p[0], p[1], p[2]) & mask;
      while (slots_[i] >= 0) i = (i + 1) & mask;
      slots_[i] = id;
    }
  }

  std::vector<int> slots_;
  std::vector<std::array<Bits, 3>> points_;
};
using ExactWelder = ExactWelderT<double>;

// Appends the fan triangulation of a polygon (corner ids already resolved) to `out`.
inline void fan_triangulate(const int* ids, std::size_t n, std::vector<Triangle>& out) {
  for (std::size_t k = 1; k + 1 < n; ++k) out.push_back({ids[0], ids[k], ids[k + 1]});
}

// Polygons with more than three corners, as fanned while reading: the first triangle of each fan
// and its corner ids (corners[start[k] .. start[k + 1])).
struct PolygonLog {
  std::vector<int> first_triangle;
  std::vector<int> start;
  std::vector<int> corners;
};

// Appends a face: a triangle as is, a larger polygon fanned and logged.
void add_polygon(const int* ids, std::size_t n, std::vector<Triangle>& tris, PolygonLog& log);

// Once every vertex is known and every id checked: replaces the fan of each logged polygon that is
// not convex in its plane by an ear-clipping triangulation (same count, same orientation).
void retriangulate_concave(SurfaceMesh& s, const PolygonLog& log);

// Per-format parsers over bytes already in memory. `name` is the file name used in errors.
SurfaceMesh parse_stl(std::string_view bytes, const std::string& name, PolygonLog& polygons);
SurfaceMesh parse_obj(std::string_view bytes, const std::string& name, PolygonLog& polygons);
SurfaceMesh parse_off(std::string_view bytes, const std::string& name, PolygonLog& polygons);
SurfaceMesh parse_ply(std::string_view bytes, const std::string& name, PolygonLog& polygons);

}  // namespace hf::detail
