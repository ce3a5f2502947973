// Surface readers and writers: every format variant built byte by byte, exact results, round
// trips, welding, and errors that name the place (plus a little fuzzing: never a crash).
#include "geometry/surface_io.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "geometry/shapes.hpp"
#include "src/common/errors.hpp"

namespace hf {
namespace {

namespace fs = std::filesystem;

// A fresh directory per test, removed afterwards.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("hexforge_surface_io_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

template <class T>
void put(std::string& out, T v, bool big_endian = false) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big_endian) std::reverse(b, b + sizeof(T));
  out.append(b, sizeof(T));
}

// Expects `fn` to throw InputError whose message contains every fragment.
template <class Fn>
void expect_input_error(Fn fn, const std::vector<std::string>& fragments) {
  try {
    fn();
    ADD_FAILURE() << "no InputError thrown";
  } catch (const InputError& e) {
    for (const auto& f : fragments) EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what() << " lacks " << f;
  }
}

// Unit tetrahedron, outward: the reference for most formats.
const std::vector<Vec3> kTetV = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
const std::vector<Triangle> kTetT = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};

std::string binary_stl(const std::string& header80, const std::vector<std::array<Vec3, 3>>& facets) {
  std::string h = header80;
  h.resize(80, ' ');
  std::string out = h;
  put<std::uint32_t>(out, static_cast<std::uint32_t>(facets.size()));
  for (const auto& f : facets) {
    for (int k = 0; k < 3; ++k) put<float>(out, 0.0f);
    for (const auto& p : f)
      for (int k = 0; k < 3; ++k) put<float>(out, static_cast<float>(p[k]));
    out.append(2, '\0');
  }
  return out;
}

std::vector<std::array<Vec3, 3>> tet_facets() {
  std::vector<std::array<Vec3, 3>> f;
  for (const auto& t : kTetT) f.push_back({kTetV[t[0]], kTetV[t[1]], kTetV[t[2]]});
  return f;
}

TEST(SurfaceFormat, ExtensionIsCaseInsensitiveAndUnknownOnesAreNamed) {
  EXPECT_EQ(surface_format_of("a/b/part.STL"), SurfaceFormat::stl);
  EXPECT_EQ(surface_format_of("x.Obj"), SurfaceFormat::obj);
  EXPECT_EQ(surface_format_of("x.off"), SurfaceFormat::off);
  EXPECT_EQ(surface_format_of("x.PLY"), SurfaceFormat::ply);
  expect_input_error([] { surface_format_of("mesh.vtu"); }, {"mesh.vtu", ".vtu", ".stl .obj .off .ply"});
  expect_input_error([] { surface_format_of("dir.v2/mesh"); }, {"no extension"});
}

TEST(StlReader, BinaryWithSolidHeaderIsReadAsBinaryAndWelded) {
  std::string bytes = binary_stl("solid but binary", tet_facets());
  SurfaceMesh s = parse_surface(bytes, SurfaceFormat::stl, "t.stl");
  ASSERT_EQ(s.vertices.size(), 4u);  // 12 corners welded to 4
  ASSERT_EQ(s.triangles.size(), 4u);
  // Vertices in first-seen order: facet 0 gives 0, 2, 1.
  EXPECT_EQ(s.vertices[0], kTetV[0]);
  EXPECT_EQ(s.vertices[1], kTetV[2]);
  EXPECT_EQ(s.vertices[2], kTetV[1]);
  EXPECT_EQ(s.vertices[3], kTetV[3]);
  for (std::size_t i = 0; i < 4; ++i)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(s.vertices[s.triangles[i][k]], kTetV[kTetT[i][k]]);
  EXPECT_EQ(s.source, "t.stl");
}

TEST(StlReader, NegativeZeroWeldsWithZero) {
  auto f = tet_facets();
  f[1][0] = Vec3(-0.0, 0.0, -0.0);
  SurfaceMesh s = parse_surface(binary_stl("x", f), SurfaceFormat::stl, "t.stl");
  EXPECT_EQ(s.vertices.size(), 4u);
}

TEST(StlReader, AsciiWithSeveralSolidsQuadLoopAndOddSpacing) {
  const std::string text =
      "solid first one\n"
      "  facet normal 0 0 -1\n    outer loop\n      vertex 0 0 0\n      vertex 0 1 0\n      vertex 1 0 0\n"
      "    endloop\n  endfacet\n"
      "endsolid first one\n"
      "SOLID second\n"
      "FACET NORMAL 0 0 0 OUTER LOOP VERTEX 0 0 0 VERTEX 1 0 0 VERTEX 1e0 +0 1 VERTEX 0 0 1.0 ENDLOOP ENDFACET\r\n"
      "endsolid\n";
  SurfaceMesh s = parse_surface(text, SurfaceFormat::stl, "a.stl");
  ASSERT_EQ(s.triangles.size(), 3u);  // one triangle + a quad fanned into two
  ASSERT_EQ(s.vertices.size(), 5u);
  EXPECT_EQ(s.vertices[3], Vec3(1, 0, 1));
  EXPECT_EQ(s.triangles[1], (Triangle{0, 2, 3}));
  EXPECT_EQ(s.triangles[2], (Triangle{0, 3, 4}));
}

TEST(StlReader, AsciiErrorsNameTheLine) {
  expect_input_error([] { parse_surface("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 zero\n", SurfaceFormat::stl, "e.stl"); },
                     {"e.stl", "line 4", "vertex z"});
  expect_input_error([] { parse_surface("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n", SurfaceFormat::stl, "e.stl"); },
                     {"end of file", "truncated"});
  expect_input_error([] {
    parse_surface("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid\n",
                  SurfaceFormat::stl, "e.stl");
  }, {"2 vertices", "line 3"});
}

TEST(StlReader, BinarySizeMismatchIsTruncation) {
  std::string bytes = binary_stl("binary", tet_facets());
  expect_input_error([&] { parse_surface(bytes.substr(0, bytes.size() - 7), SurfaceFormat::stl, "b.stl"); },
                     {"b.stl", "declares 4 triangles", "byte offset 80", "truncated"});
  expect_input_error([&] { parse_surface(bytes.substr(0, 50), SurfaceFormat::stl, "b.stl"); }, {"too short"});
  expect_input_error([] { parse_surface("", SurfaceFormat::stl, "b.stl"); }, {"too short"});
}

TEST(ObjReader, NegativeIndicesQuadsSlashesAndIgnoredStatements) {
  const std::string text =
      "# a unit square pyramid\nmtllib m.mtl\no pyramid\ng base\n"
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n"
      "usemtl steel\ns off\n"
      "f -1 -2 -3 -4\n"  // the base quad, relative indices, facing -z
      "v 0.5 0.5 1  # apex, with a comment\n"
      "f 1/1/1 2/1/1 5/1/1\nf 2//1 3//1 5//1\nf 3/1 4/1 5/1\nf -2 -5 -1\n"
      "l 1 2\n";
  SurfaceMesh s = parse_surface(text, SurfaceFormat::obj, "p.obj");
  ASSERT_EQ(s.vertices.size(), 5u);
  ASSERT_EQ(s.triangles.size(), 6u);
  EXPECT_EQ(s.triangles[0], (Triangle{3, 2, 1}));
  EXPECT_EQ(s.triangles[1], (Triangle{3, 1, 0}));
  EXPECT_EQ(s.triangles[2], (Triangle{0, 1, 4}));
  EXPECT_EQ(s.triangles[3], (Triangle{1, 2, 4}));
  EXPECT_EQ(s.triangles[4], (Triangle{2, 3, 4}));
  EXPECT_EQ(s.triangles[5], (Triangle{3, 0, 4}));
  EXPECT_EQ(s.vertices[4], Vec3(0.5, 0.5, 1));
}

TEST(ObjReader, ByteOrderMarkIsSkipped) {
  SurfaceMesh s = parse_surface("\xEF\xBB\xBFv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", SurfaceFormat::obj, "bom.obj");
  EXPECT_EQ(s.triangles.size(), 1u);
  SurfaceMesh o = parse_surface("\xEF\xBB\xBFOFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", SurfaceFormat::off, "bom.off");
  EXPECT_EQ(o.triangles.size(), 1u);
}

TEST(ObjReader, ErrorsNameTheLine) {
  expect_input_error([] { parse_surface("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", SurfaceFormat::obj, "o.obj"); },
                     {"o.obj", "line 4", "out of range"});
  expect_input_error([] { parse_surface("v 0 0 0\nf 0 1 2\n", SurfaceFormat::obj, "o.obj"); }, {"index 0", "line 2"});
  expect_input_error([] { parse_surface("v 0 0 0\nf -1 -2 -3\n", SurfaceFormat::obj, "o.obj"); }, {"relative", "line 2"});
  expect_input_error([] { parse_surface("v 0 0\n", SurfaceFormat::obj, "o.obj"); }, {"vertex z", "line 1"});
  expect_input_error([] { parse_surface("v 0 0 0\nbanana 1\n", SurfaceFormat::obj, "o.obj"); },
                     {"unknown OBJ statement 'banana'", "line 2"});
  expect_input_error([] { parse_surface("v 0 0 0\nv 1 1 1\nf 1 2\n", SurfaceFormat::obj, "o.obj"); }, {"2 vertices"});
  expect_input_error([] { parse_surface(std::string("v 0 0 0\nv 1\0 1 1\n", 17), SurfaceFormat::obj, "o.obj"); },
                     {"binary", "line 2"});
}

TEST(OffReader, CommentsCountsOnHeaderLineColoursAndPolygons) {
  const std::string text =
      "# leading comment\n\nCOFF 5 2 0 # counts on the header line\n"
      "0 0 0 255 0 0 255\n1 0 0 255 0 0 255\n# comment between vertices\n1 1 0 0 255 0 255\n"
      "0 1 0 0 0 255 255\n0.5 0.5 -1e-1 1 1 1 1\n"
      "4 0 3 2 1 0.5 0.5 0.5 1\n"  // quad with a face colour
      "3 0 1 4\n";
  SurfaceMesh s = parse_surface(text, SurfaceFormat::off, "c.off");
  ASSERT_EQ(s.vertices.size(), 5u);
  ASSERT_EQ(s.triangles.size(), 3u);
  EXPECT_EQ(s.vertices[4], Vec3(0.5, 0.5, -0.1));
  EXPECT_EQ(s.triangles[0], (Triangle{0, 3, 2}));
  EXPECT_EQ(s.triangles[1], (Triangle{0, 2, 1}));
  EXPECT_EQ(s.triangles[2], (Triangle{0, 1, 4}));
}

TEST(PolygonFaces, ConcavePolygonIsEarClippedNotFolded) {
  // An L-shaped hexagon starting at a corner that cannot see the whole outline: a fan from it
  // would fold a triangle back over the others.
  const std::string text = "OFF\n6 1 0\n2 1 0\n1 1 0\n1 2 0\n0 2 0\n0 0 0\n2 0 0\n6 0 1 2 3 4 5\n";
  SurfaceMesh s = parse_surface(text, SurfaceFormat::off, "l.off");
  ASSERT_EQ(s.triangles.size(), 4u);
  double signed_area = 0, total_area = 0;
  for (const auto& t : s.triangles) {
    const Vec3 n = (s.vertices[t[1]] - s.vertices[t[0]]).cross(s.vertices[t[2]] - s.vertices[t[0]]);
    EXPECT_GT(n.z(), 0.0);  // every triangle keeps the polygon's orientation
    signed_area += 0.5 * n.z();
    total_area += 0.5 * n.norm();
  }
  EXPECT_DOUBLE_EQ(signed_area, 3.0);
  EXPECT_DOUBLE_EQ(total_area, 3.0);
  // The same outline in OBJ (any format logs its polygons).
  SurfaceMesh o = parse_surface("v 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nv 0 0 0\nv 2 0 0\nf 1 2 3 4 5 6\n", SurfaceFormat::obj, "l.obj");
  EXPECT_EQ(o.triangles, s.triangles);
  // On request, the plain fan (what most tools do), folded triangle and all.
  ReadOptions fan;
  fan.polygons = PolygonTriangulation::fan;
  SurfaceMesh f = parse_surface(text, SurfaceFormat::off, "l.off", fan);
  EXPECT_EQ(f.triangles, (std::vector<Triangle>{{0, 1, 2}, {0, 2, 3}, {0, 3, 4}, {0, 4, 5}}));
  EXPECT_EQ(parse_polygon_triangulation("fan"), PolygonTriangulation::fan);
  EXPECT_EQ(parse_polygon_triangulation(to_string(PolygonTriangulation::ear_clip_concave)),
            PolygonTriangulation::ear_clip_concave);
  EXPECT_THROW(parse_polygon_triangulation("earcut"), OptionError);
  // Convex polygons keep the fan from their first corner.
  SurfaceMesh c = parse_surface("OFF\n5 1 0\n0 0 0\n2 0 0\n3 1 0\n1 2 0\n-1 1 0\n5 0 1 2 3 4\n", SurfaceFormat::off, "c.off");
  EXPECT_EQ(c.triangles, (std::vector<Triangle>{{0, 1, 2}, {0, 2, 3}, {0, 3, 4}}));
}

TEST(OffReader, HeaderQuirks) {
  // Counts on the next line without the edge count; NOFF normals; no header keyword at all.
  SurfaceMesh a = parse_surface("OFF\n3 1\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", SurfaceFormat::off, "a.off");
  EXPECT_EQ(a.triangles.size(), 1u);
  SurfaceMesh b = parse_surface("NOFF\n3 1 3\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n", SurfaceFormat::off, "b.off");
  EXPECT_EQ(b.vertices[1], Vec3(1, 0, 0));
  SurfaceMesh c = parse_surface("3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 2 1 0\n", SurfaceFormat::off, "c.off");
  EXPECT_EQ(c.triangles[0], (Triangle{2, 1, 0}));
  // Counts split over lines after the header.
  SurfaceMesh d = parse_surface("OFF\n# c\n3\n1\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", SurfaceFormat::off, "d.off");
  EXPECT_EQ(d.triangles.size(), 1u);
}

TEST(OffReader, ErrorsNameTheLine) {
  expect_input_error([] { parse_surface("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", SurfaceFormat::off, "e.off"); },
                     {"e.off", "line 6", "references vertex 3"});
  expect_input_error([] { parse_surface("OFF\n3 1 0\n0 0 0\n1 0 0\n", SurfaceFormat::off, "e.off"); }, {"truncated"});
  expect_input_error([] { parse_surface("OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", SurfaceFormat::off, "e.off"); },
                     {"all faces"});
  expect_input_error([] { parse_surface("OFF\n999999999 1 0\n0 0 0\n", SurfaceFormat::off, "e.off"); }, {"impossible counts"});
  expect_input_error([] { parse_surface("4OFF\n", SurfaceFormat::off, "e.off"); }, {"not a 3-D"});
  expect_input_error([] { parse_surface("OFF BINARY\n", SurfaceFormat::off, "e.off"); }, {"binary OFF"});
  expect_input_error([] { parse_surface("PLY\n", SurfaceFormat::off, "e.off"); }, {"expected an OFF header", "line 1"});
  expect_input_error([] { parse_surface("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", SurfaceFormat::off, "e.off"); },
                     {"face 0 has 2 vertices"});
}

// PLY with extra elements and properties around the ones we keep.
std::string ply_header(const std::string& format, const std::string& coord, const std::string& count,
                       const std::string& index, const std::string& list_name) {
  return "ply\nformat " + format + " 1.0\ncomment made by a test\nobj_info nothing\n"
         "element material 1\nproperty list uchar float weights\nproperty int id\n"
         "element vertex 4\nproperty " + coord + " x\nproperty uchar flag\nproperty " + coord + " y\n"
         "property list uchar int neighbours\nproperty " + coord + " z\n"
         "element face 4\nproperty short group\nproperty list " + count + " " + index + " " + list_name + "\n"
         "property uchar red\n"
         "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n";
}

TEST(PlyReader, AsciiWithSkippedElementsAndProperties) {
  std::string text = ply_header("ascii", "float", "uchar", "int", "vertex_indices");
  text += "2 0.5 0.25 7\n";
  for (int v = 0; v < 4; ++v)
    text += std::to_string(kTetV[v].x()) + " 9 " + std::to_string(kTetV[v].y()) + " 2 5 6 " +
            std::to_string(kTetV[v].z()) + "\n";
  for (const auto& t : kTetT) text += "1 3 " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " + std::to_string(t[2]) + " 200\n";
  text += "0 1\n";
  SurfaceMesh s = parse_surface(text, SurfaceFormat::ply, "a.ply");
  EXPECT_EQ(s.vertices, kTetV);
  EXPECT_EQ(s.triangles, kTetT);
}

std::string binary_ply(bool big, const std::string& coord, const std::string& count, const std::string& index,
                       const std::string& list_name) {
  std::string out = ply_header(big ? "binary_big_endian" : "binary_little_endian", coord, count, index, list_name);
  put<std::uint8_t>(out, 2);
  put<float>(out, 0.5f, big);
  put<float>(out, 0.25f, big);
  put<std::int32_t>(out, 7, big);
  for (const auto& p : kTetV) {
    auto c = [&](double v) {
      if (coord == "double") put<double>(out, v, big);
      else if (coord == "float") put<float>(out, static_cast<float>(v), big);
      else put<std::int16_t>(out, static_cast<std::int16_t>(v), big);
    };
    c(p.x());
    put<std::uint8_t>(out, 9);
    c(p.y());
    put<std::uint8_t>(out, 2);
    put<std::int32_t>(out, 5, big);
    put<std::int32_t>(out, 6, big);
    c(p.z());
  }
  for (const auto& t : kTetT) {
    put<std::int16_t>(out, 1, big);
    if (count == "uchar") put<std::uint8_t>(out, 3); else put<std::int32_t>(out, 3, big);
    for (int id : t) {
      if (index == "uint") put<std::uint32_t>(out, static_cast<std::uint32_t>(id), big);
      else put<std::int32_t>(out, id, big);
    }
    put<std::uint8_t>(out, 200);
  }
  put<std::int32_t>(out, 0, big);
  put<std::int32_t>(out, 1, big);
  return out;
}

TEST(PlyReader, BinaryBigEndianDoubleCoordinates) {
  SurfaceMesh s = parse_surface(binary_ply(true, "double", "uchar", "int", "vertex_indices"), SurfaceFormat::ply, "be.ply");
  EXPECT_EQ(s.vertices, kTetV);
  EXPECT_EQ(s.triangles, kTetT);
}

TEST(PlyReader, BinaryLittleEndianVariants) {
  for (const char* coord : {"float", "double", "short"})
    for (const char* count : {"uchar", "int"})
      for (const char* index : {"int", "uint"})
        for (const char* name : {"vertex_indices", "vertex_index"}) {
          SCOPED_TRACE(std::string(coord) + " " + count + " " + index + " " + name);
          SurfaceMesh s = parse_surface(binary_ply(false, coord, count, index, name), SurfaceFormat::ply, "le.ply");
          EXPECT_EQ(s.vertices, kTetV);
          EXPECT_EQ(s.triangles, kTetT);
          SurfaceMesh b = parse_surface(binary_ply(true, coord, count, index, name), SurfaceFormat::ply, "be.ply");
          EXPECT_EQ(b.triangles, kTetT);
        }
}

TEST(PlyReader, ErrorsNameThePlace) {
  std::string bytes = binary_ply(false, "float", "uchar", "int", "vertex_indices");
  expect_input_error([&] { parse_surface(bytes.substr(0, bytes.size() - 20), SurfaceFormat::ply, "t.ply"); },
                     {"t.ply", "truncated", "byte offset"});
  expect_input_error([] { parse_surface("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n", SurfaceFormat::ply, "h.ply"); },
                     {"end_header"});
  expect_input_error([] { parse_surface("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n",
                                        SurfaceFormat::ply, "h.ply"); },
                     {"x, y or z", "line 3"});
  expect_input_error([] {
    parse_surface("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                  "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
                  SurfaceFormat::ply, "i.ply");
  }, {"vertex index 3 out of range", "face 0"});
  // Numbers beyond any integer type (fuzz_surface: a list length of 8.9e94 was converted to long
  // long before its range was checked: undefined behaviour), in a skipped element and in a face.
  const std::string three_vertices =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
  expect_input_error([&] {
    parse_surface(three_vertices + "element hace 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n" +
                      "1 0 8" + std::string(90, '8') + "1 2\n",
                  SurfaceFormat::ply, "u.ply");
  }, {"u.ply", "bad list length", "line 13"});
  expect_input_error([&] {
    parse_surface(three_vertices + "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n" +
                      "3 0 1 1e300\n",
                  SurfaceFormat::ply, "u.ply");
  }, {"u.ply", "vertex index 1e+300 out of range", "face 0"});
  expect_input_error([&] {
    parse_surface(three_vertices + "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n" +
                      "3 0 1 nan\n",
                  SurfaceFormat::ply, "u.ply");
  }, {"u.ply"});
  expect_input_error([] { parse_surface("ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n", SurfaceFormat::ply, "h.ply"); },
                     {"unknown PLY property type 'quad'", "line 4"});
  expect_input_error([] { parse_surface("ply\nformat xdr 1.0\nend_header\n", SurfaceFormat::ply, "h.ply"); }, {"unknown PLY format"});
  expect_input_error([] { parse_surface("solid x\n", SurfaceFormat::ply, "h.ply"); }, {"not a PLY file"});
  expect_input_error([] {
    parse_surface("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0\n",
                  SurfaceFormat::ply, "h.ply");
  }, {"truncated"});
}

SurfaceMesh float_exact_box() {
  // Coordinates exactly representable in float32, so the STL round trip is exact too.
  return shapes::box(Vec3(-1.5, 0.25, 2), Vec3(3.75, 1, 8.5));
}

TEST(SurfaceWriter, RoundTripsEveryFormat) {
  TempDir dir;
  SurfaceMesh box = float_exact_box();
  box.vertices[0] = Vec3(0.1, 1.0 / 3.0, 1e-300);  // doubles that need all 17 digits (not for STL)
  for (const char* ext : {"obj", "off", "ply"}) {
    std::string path = dir.file(std::string("box.") + ext);
    write_surface(path, box);
    SurfaceMesh back = read_surface(path);
    EXPECT_EQ(back.vertices, box.vertices) << ext;
    EXPECT_EQ(back.triangles, box.triangles) << ext;
    EXPECT_EQ(back.source, path);
  }
  SurfaceMesh fbox = float_exact_box();
  std::string stl = dir.file("box.STL");
  write_surface(stl, fbox);
  EXPECT_EQ(fs::file_size(stl), 84u + 50u * fbox.triangles.size());
  SurfaceMesh back = read_surface(stl);
  ASSERT_EQ(back.triangles.size(), fbox.triangles.size());
  ASSERT_EQ(back.vertices.size(), fbox.vertices.size());
  for (std::size_t i = 0; i < fbox.triangles.size(); ++i)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(back.vertices[back.triangles[i][k]], fbox.vertices[fbox.triangles[i][k]]);
  // Nothing but the written files is left behind (the temporary files were renamed).
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) {
    ++files;
    EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << e.path();
  }
  EXPECT_EQ(files, 4);
}

TEST(SurfaceWriter, FailuresAreIoErrorsAndLeaveNoFile) {
  TempDir dir;
  SurfaceMesh box = float_exact_box();
  EXPECT_THROW(write_surface(dir.file("missing/dir/box.obj"), box), IoError);
  EXPECT_THROW(write_surface(dir.file("box.vtk"), box), InputError);
  SurfaceMesh broken = box;
  broken.triangles[3][1] = 99;
  EXPECT_THROW(write_surface(dir.file("bad.obj"), broken), InvariantError);
  EXPECT_FALSE(fs::exists(dir.file("bad.obj")));
}

TEST(SurfaceReader, MissingFileOrDirectoryIsAnInputErrorNamingIt) {
  expect_input_error([] { read_surface("/nonexistent/dir/part.stl"); }, {"/nonexistent/dir/part.stl", "cannot open"});
  TempDir dir;
  fs::create_directories(dir.file("folder.stl"));
  expect_input_error([&] { read_surface(dir.file("folder.stl")); }, {"folder.stl", "directory"});
  write_bytes(dir.file("empty.obj"), "");
  EXPECT_TRUE(read_surface(dir.file("empty.obj")).triangles.empty());  // an empty OBJ is a valid, empty surface
  expect_input_error([&] { write_bytes(dir.file("empty.stl"), ""); read_surface(dir.file("empty.stl")); }, {"too short"});
}

TEST(Welding, ToleranceMergesNearbyVerticesInEveryFormat) {
  // Two triangles of a square whose shared corners differ by float noise.
  SurfaceMesh s;
  s.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {1 + 4e-7, 1, 0}, {0, 1, 0}, {0, 3e-7, -3e-7}};
  s.triangles = {{0, 1, 2}, {5, 3, 4}};
  TempDir dir;
  for (const char* ext : {"obj", "off", "ply", "stl"}) {
    std::string path = dir.file(std::string("w.") + ext);
    write_surface(path, s);
    SurfaceMesh raw = read_surface(path);
    EXPECT_EQ(raw.vertices.size(), 6u) << ext;  // STL's exact weld does not merge float noise
    ReadOptions opts;
    opts.weld_tolerance_world = 1e-6;
    SurfaceMesh w = read_surface(path, opts);
    ASSERT_EQ(w.vertices.size(), 4u) << ext;
    EXPECT_EQ(w.triangles[1][0], w.triangles[0][0]) << ext;  // vertex 5 merged into vertex 0
    EXPECT_EQ(w.triangles[1][1], w.triangles[0][2]) << ext;  // vertex 3 merged into vertex 2
    EXPECT_EQ(w.vertices[0], Vec3(0, 0, 0)) << ext;          // the earliest vertex is kept
  }
}

TEST(Welding, KeepsEarliestWithinToleranceAndNeverMergesNonFinite) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  SurfaceMesh s;
  s.vertices = {{0, 0, 0}, {0.9, 0, 0}, {1.6, 0, 0}, {nan, 0, 0}, {nan, 0, 0}, {0.7, 0, 0}};
  s.triangles = {{0, 1, 2}, {3, 4, 5}};
  SurfaceMesh w = s;
  // 1 merges into 0 (distance 0.9 <= 1); 2 is 0.7 from the merged-away 1 but 1.6 from 0: kept;
  // 5 is within 1 of both 0 and 2: the earliest (0) wins.
  EXPECT_EQ(weld_vertices(w, 1.0), 2u);
  ASSERT_EQ(w.vertices.size(), 4u);
  EXPECT_EQ(w.triangles[0], (Triangle{0, 0, 1}));
  EXPECT_EQ(w.triangles[1], (Triangle{2, 3, 0}));
  SurfaceMesh e = s;
  EXPECT_EQ(weld_vertices(e, 0.0), 0u);  // no bit-identical finite pair; the identical NaNs stay apart
  EXPECT_THROW(weld_vertices(e, -1.0), OptionError);
  ReadOptions bad;
  bad.weld_tolerance_world = -1e-3;
  EXPECT_THROW(parse_surface("OFF\n0 0 0\n", SurfaceFormat::off, "x.off", bad), OptionError);
}

// Random bytes, random truncations and byte flips of valid files: an InputError or a mesh whose
// ids are all in range; never a crash or another exception type.
void fuzz_one(const std::string& bytes, SurfaceFormat format) {
  try {
    SurfaceMesh s = parse_surface(bytes, format, "fuzz");
    for (const auto& t : s.triangles)
      for (int id : t) ASSERT_TRUE(id >= 0 && static_cast<std::size_t>(id) < s.vertices.size());
  } catch (const InputError&) {
  }
}

TEST(ReaderFuzz, RandomBytesTruncationsAndFlips) {
  std::mt19937 rng(12345);
  SurfaceMesh box = shapes::box(Vec3(0, 0, 0), Vec3(1, 2, 3));
  TempDir dir;
  std::vector<std::pair<SurfaceFormat, std::string>> valid;
  for (const char* ext : {"stl", "obj", "off", "ply"}) {
    std::string path = dir.file(std::string("f.") + ext);
    write_surface(path, box);
    std::ifstream f(path, std::ios::binary);
    valid.emplace_back(surface_format_of(path), std::string(std::istreambuf_iterator<char>(f), {}));
  }
  valid.emplace_back(SurfaceFormat::ply, binary_ply(true, "double", "uchar", "int", "vertex_indices"));
  valid.emplace_back(SurfaceFormat::ply, binary_ply(false, "float", "int", "uint", "vertex_index"));
  valid.emplace_back(SurfaceFormat::stl, std::string("solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n"
                                                     "vertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid a\n"));
  for (const auto& [format, bytes] : valid) {
    SCOPED_TRACE(to_string(format));
    for (std::size_t n = 0; n < bytes.size(); n += 1 + n / 40) fuzz_one(bytes.substr(0, n), format);
    for (int trial = 0; trial < 200; ++trial) {
      std::string b = bytes;
      for (int k = 0; k < 4; ++k) b[rng() % b.size()] = static_cast<char>(rng());
      fuzz_one(b, format);
    }
  }
  for (SurfaceFormat format : {SurfaceFormat::stl, SurfaceFormat::obj, SurfaceFormat::off, SurfaceFormat::ply}) {
    SCOPED_TRACE(to_string(format));
    for (int trial = 0; trial < 200; ++trial) {
      std::string b(rng() % 400, '\0');
      for (char& c : b) c = static_cast<char>(rng());
      if (trial % 4 == 1) b = "solid " + b;
      if (trial % 4 == 2) b = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nend_header\n" + b;
      if (trial % 4 == 3) b = "OFF\n3 1 0\n" + b;
      fuzz_one(b, format);
    }
  }
}

}  // namespace
}  // namespace hf
