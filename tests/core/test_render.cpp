// The software rasteriser: PNG bytes that decode to the requested size, a picture that is not blank,
// the low-quality colour where the bad hex projects, the worst-hex outline, the clip view, the
// histogram's counts, and the option parsers' errors.
#include <gtest/gtest.h>

#include <cmath>

#include "src/common/errors.hpp"
#include "src/quality.hpp"
#include "src/render.hpp"
#include "tests/support/grid_mesh.hpp"

#define STB_IMAGE_IMPLEMENTATION
#define STB_IMAGE_STATIC
#include <stb_image.h>

namespace hf {
namespace {

// 4x4x4 unit cubes with the outer corner node (4,4,4) pulled toward the block: that corner hex
// (the last one) gets a low scaled Jacobian.
HexMesh grid_with_bad_corner(const Vec3& pulled_to = Vec3(3.25, 3.25, 3.25)) {
  HexMesh m = test::block_mesh(4, 4, 4);
  for (Vec3& p : m.positions)
    if ((p - Vec3(4, 4, 4)).norm() < 1e-12) p = pulled_to;
  return m;
}

int corner_hex(const HexMesh& m) {
  for (int h = 0; h < m.hex_count(); ++h)
    for (int v : m.hexes[h])
      if ((m.positions[v] - Vec3(3.25, 3.25, 3.25)).norm() < 1e-12) return h;
  return -1;
}

double variance(const RgbImage& img) {
  double sum = 0, sum2 = 0;
  for (std::uint8_t v : img.rgb) sum += v, sum2 += double(v) * v;
  const double n = static_cast<double>(img.rgb.size());
  return sum2 / n - (sum / n) * (sum / n);
}

bool reddish(const std::array<std::uint8_t, 3>& c) { return c[0] > 90 && c[0] > 2 * c[2] && c[0] > c[1] + 30; }
bool bluish(const std::array<std::uint8_t, 3>& c) { return c[2] > c[0] + 20; }

struct Decoded {
  int width = 0, height = 0, channels = 0;
  std::vector<std::uint8_t> rgb;
};

Decoded decode(const std::string& png) {
  Decoded d;
  unsigned char* data = stbi_load_from_memory(reinterpret_cast<const unsigned char*>(png.data()),
                                              static_cast<int>(png.size()), &d.width, &d.height, &d.channels, 3);
  if (data) {
    d.rgb.assign(data, data + static_cast<std::size_t>(d.width) * d.height * 3);
    stbi_image_free(data);
  }
  return d;
}

TEST(Render, PngDecodesToTheRequestedSizeAndIsNotBlank) {
  const HexMesh m = grid_with_bad_corner();
  RenderOptions o;
  o.width_px = 320;
  o.height_px = 200;
  const RgbImage img = render_mesh(m, o);
  ASSERT_EQ(img.width, 320);
  ASSERT_EQ(img.height, 200);
  const Decoded d = decode(encode_png(img));
  ASSERT_FALSE(d.rgb.empty()) << stbi_failure_reason();
  EXPECT_EQ(d.width, 320);
  EXPECT_EQ(d.height, 200);
  EXPECT_EQ(d.rgb, img.rgb);  // lossless
  EXPECT_GT(variance(img), 200.0);
}

TEST(Render, IsDeterministic) {
  const HexMesh m = grid_with_bad_corner();
  RenderOptions o;
  o.width_px = 200;
  o.height_px = 150;
  EXPECT_EQ(encode_png(render_mesh(m, o)), encode_png(render_mesh(m, o)));
}

TEST(Render, TheBadHexShowsTheLowQualityColourWhereItProjects) {
  const HexMesh m = grid_with_bad_corner();
  const int bad = corner_hex(m);
  ASSERT_GE(bad, 0);
  const double sj = hex_scaled_jacobian(hex_corners(m, bad));
  ASSERT_LT(sj, 0.2);
  RenderOptions o;
  o.width_px = 400;
  o.height_px = 300;
  o.worst_hex_count = 0;  // no outline over the colour
  const RgbImage img = render_mesh(m, o);
  // The bad hex's visible faces around the pulled corner: sample the projection of the points a
  // third of the way from the pulled node to its three outer-face neighbours' face centres.
  int red = 0, samples = 0;
  for (const Vec3& p : {Vec3(3.6, 3.6, 4.0), Vec3(3.6, 4.0, 3.6), Vec3(4.0, 3.6, 3.6)}) {
    const auto px = render_project(m, o, p);
    const int x = static_cast<int>(px[0]), y = static_cast<int>(px[1]);
    ASSERT_TRUE(x >= 0 && y >= 0 && x < img.width && y < img.height);
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx, ++samples) red += reddish(img.pixel(x + dx, y + dy));
  }
  EXPECT_GE(red, samples / 2) << red << " of " << samples << " samples are red";
  // A good hex (the one at the +x+y corner at the bottom, front face in view) is blue.
  const auto good = render_project(m, o, Vec3(3.5, 4.0, 0.5));
  EXPECT_TRUE(bluish(img.pixel(static_cast<int>(good[0]), static_cast<int>(good[1]))));
}

TEST(Render, TheWorstHexesAreOutlinedEvenWhenHidden) {
  // A bad hex deep inside: the middle node of the block pulled aside.
  HexMesh m = test::block_mesh(4, 4, 4);
  for (Vec3& p : m.positions)
    if ((p - Vec3(2, 2, 2)).norm() < 1e-12) p = Vec3(2.7, 2.7, 2.7);
  RenderOptions o;
  o.width_px = 300;
  o.height_px = 240;
  const RgbImage img = render_mesh(m, o);
  const auto c = render_project(m, o, Vec3(2.7, 2.7, 2.7));  // a corner of the worst hexes
  int magenta = 0;
  for (int dy = -2; dy <= 2; ++dy)
    for (int dx = -2; dx <= 2; ++dx)
      if (img.pixel(static_cast<int>(c[0]) + dx, static_cast<int>(c[1]) + dy) == kWorstHexColour) ++magenta;
  EXPECT_GT(magenta, 0);
  o.worst_hex_count = 0;
  const RgbImage plain = render_mesh(m, o);
  for (std::size_t i = 0; i + 2 < plain.rgb.size(); i += 3)
    ASSERT_FALSE(plain.rgb[i] == 255 && plain.rgb[i + 1] == 0 && plain.rgb[i + 2] == 255);
}

TEST(Render, ClipShowsTheInteriorLayers) {
  // Colour by layer: mark the hexes of the middle as envelope layers; only a clip shows them.
  HexMesh m = test::block_mesh(6, 6, 6);
  for (int h = 0; h < m.hex_count(); ++h) {
    Vec3 c = Vec3::Zero();
    for (int v : m.hexes[h]) c += m.positions[v] / 8.0;
    if ((c - Vec3(3, 3, 3)).cwiseAbs().maxCoeff() < 2.0) m.layer[h] = HexLayer::EnvelopeStep2;
  }
  RenderOptions o;
  o.width_px = 300;
  o.height_px = 240;
  o.color = RenderColor::Layer;
  o.colour_bar = false;
  auto count_green = [](const RgbImage& img) {
    int n = 0;
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) {
        const auto c = img.pixel(x, y);
        n += c[1] > c[0] + 20 && c[1] > c[2] + 20;  // the envelope-2 colour (89, 161, 79), shaded
      }
    return n;
  };
  EXPECT_EQ(count_green(render_mesh(m, o)), 0);
  for (ClipAxis axis : {ClipAxis::X, ClipAxis::Y, ClipAxis::Z}) {
    o.clip = axis;
    EXPECT_GT(count_green(render_mesh(m, o)), 500) << clip_axis_name(axis);
  }
}

TEST(Render, EveryViewAndColourDraws) {
  const HexMesh m = grid_with_bad_corner();
  for (const char* v : {"iso", "x", "-x", "y", "-y", "z", "-z"})
    for (const char* c : {"sj", "oddy", "layer", "patch"}) {
      RenderOptions o;
      o.view = parse_render_view(v);
      o.color = parse_render_color(c);
      o.width_px = 120;
      o.height_px = 90;
      EXPECT_GT(variance(render_mesh(m, o)), 100.0) << v << " " << c;
    }
}

TEST(Render, HistogramCountsMatchTheMesh) {
  const HexMesh m = grid_with_bad_corner();
  const QualitySummary q = summarize_quality(m);
  ASSERT_EQ(q.scaled_jacobian.bin_counts.size(), 6u);
  int total = 0;
  for (int n : q.scaled_jacobian.bin_counts) total += n;
  EXPECT_EQ(total, 64);
  EXPECT_EQ(q.scaled_jacobian.bin_counts[0], 1);   // the bad hex is inverted
  EXPECT_EQ(q.scaled_jacobian.bin_counts[5], 63);  // every other cube in 0.8-1
  const RgbImage img = render_histogram(q.scaled_jacobian, 480, 300);
  EXPECT_EQ(img.width, 480);
  EXPECT_EQ(img.height, 300);
  EXPECT_GT(variance(img), 100.0);
  // The tallest bar is the last (0.8-1): blue; the <0 bar is red; the 0-0.2 slot is empty.
  const int margin = 480 / 40;
  const double slot = (480 - 2 * margin) / 6.0;
  const int base_y = 300 - margin - 10 - 3;
  EXPECT_TRUE(bluish(img.pixel(static_cast<int>(margin + 5.5 * slot), base_y)));
  EXPECT_TRUE(reddish(img.pixel(static_cast<int>(margin + 0.5 * slot), base_y)));
  EXPECT_EQ(img.pixel(static_cast<int>(margin + 1.2 * slot), base_y), (std::array<std::uint8_t, 3>{255, 255, 255}));
}

TEST(Render, WorstHexesPutDegenerateFirst) {
  const std::vector<double> sj = {0.9, 0.1, kVerdictDblMax, -0.5, 0.1};
  EXPECT_EQ(worst_hexes(sj, 3), (std::vector<int>{2, 3, 1}));
  EXPECT_EQ(worst_hexes(sj, 10).size(), 5u);
}

TEST(Render, ColourMapEnds) {
  EXPECT_EQ(scaled_jacobian_colour(-0.3), scaled_jacobian_colour(0.0));
  EXPECT_EQ(scaled_jacobian_colour(kVerdictDblMax), scaled_jacobian_colour(0.0));  // degenerate: red
  EXPECT_TRUE(reddish(scaled_jacobian_colour(0.0)));
  EXPECT_TRUE(bluish(scaled_jacobian_colour(1.0)));
}

TEST(Render, ParsersNameTheValidValues) {
  EXPECT_EQ(parse_render_view("-y"), RenderView::MinusY);
  EXPECT_EQ(parse_clip_axis("z"), ClipAxis::Z);
  const ImageSizePx s = parse_image_size("640x480");
  EXPECT_EQ(s.width_px, 640);
  EXPECT_EQ(s.height_px, 480);
  try {
    parse_render_view("top");
    FAIL();
  } catch (const OptionError& e) {
    EXPECT_EQ(e.option(), "view");
    EXPECT_NE(std::string(e.what()).find("iso, x, -x, y, -y, z, -z"), std::string::npos) << e.what();
  }
  try {
    parse_render_color("rainbow");
    FAIL();
  } catch (const OptionError& e) {
    EXPECT_NE(std::string(e.what()).find("sj, oddy, layer, patch"), std::string::npos) << e.what();
  }
  for (const char* bad : {"640", "x480", "640x", "0x480", "640x99999", "axb", "-5x5", "100000x100"})
    EXPECT_THROW(parse_image_size(bad), OptionError) << bad;
}

TEST(Render, EmptyMeshGivesABackgroundPicture) {
  HexMesh m;
  RenderOptions o;
  o.width_px = 64;
  o.height_px = 48;
  const RgbImage img = render_mesh(m, o);
  EXPECT_EQ(img.rgb.size(), 64u * 48u * 3u);
}

TEST(Render, BadNodeIdIsAnInputError) {
  HexMesh m = test::block_mesh(1, 1, 1);
  m.hexes[0][3] = 99;
  EXPECT_THROW(render_mesh(m, {}), InputError);
}

}  // namespace
}  // namespace hf
