#pragma once
// Pictures of a hex mesh without a GPU, a display or VTK: a small software rasteriser.
//
// render_mesh() draws the boundary quads of the mesh (boundary_quads(), or of the half that a
// clip keeps) in an orthographic view, flat-shaded (Lambert on the face normal, plus ambient)
// with a z-buffer; element edges are darkened where a pixel's neighbour belongs to another quad
// (faded out where quads are smaller than a few pixels, so a fine mesh does not turn black).
// Each quad takes the colour of its owning hex: scaled Jacobian by default (colour bar on the
// right), Oddy, layer (primitive / envelope 1 / envelope 2) or surface patch. The worst hexes
// (lowest scaled Jacobian; degenerate ones first, as hexcheck) are outlined on top, without depth
// test, in magenta, so they show even inside the part.
//
// Clip: the hexes whose centre lies on the viewer's side of the mid plane of the bounding box
// across the clip axis are dropped; the faces the cut exposes are drawn (coloured by their hex),
// so the interior layers show.
//
// render_histogram() draws the scaled-Jacobian histogram with hexcheck's bins (<0, 0-0.2, ...,
// 0.8-1; degenerate hexes left out and counted in the caption), a count above each bar.
//
// Text uses a built-in 5x7 bitmap font (upper case, digits, a few signs). Output is
// deterministic: the same mesh and options give the same bytes.
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "src/hex_mesh.hpp"
#include "src/quality.hpp"

namespace hf {

// The direction the camera looks from: "iso" (from +x+y+z, z up), "x" (from +x), "-x", "y",
// "-y", "z" (from +z, y up), "-z".
enum class RenderView { Iso, PlusX, MinusX, PlusY, MinusY, PlusZ, MinusZ };
// "sj" (scaled Jacobian), "oddy", "layer", "patch".
enum class RenderColor { ScaledJacobian, Oddy, Layer, Patch };
// "none", "x", "y", "z".
enum class ClipAxis { None, X, Y, Z };

// Parsers: OptionError (option "view", "color", "clip", "size") listing the valid values otherwise.
RenderView parse_render_view(std::string_view name);
RenderColor parse_render_color(std::string_view name);
ClipAxis parse_clip_axis(std::string_view name);
const char* render_view_name(RenderView view);
const char* render_color_name(RenderColor color);
const char* clip_axis_name(ClipAxis axis);

struct ImageSizePx {
  int width_px = 0;
  int height_px = 0;
};
inline constexpr int kMinImageSidePx = 16;
inline constexpr int kMaxImageSidePx = 8192;
// "WxH" with both in [kMinImageSidePx, kMaxImageSidePx], e.g. "800x600".
ImageSizePx parse_image_size(std::string_view text);

struct RenderOptions {
  RenderView view = RenderView::Iso;                  // where the camera looks from
  int width_px = 800;                                 // picture width in pixels
  int height_px = 600;                                // picture height in pixels
  RenderColor color = RenderColor::ScaledJacobian;    // what a face's colour shows
  ClipAxis clip = ClipAxis::None;                     // cut through the middle across this axis
  int worst_hex_count = 10;                           // hexes outlined on top (lowest scaled Jacobian)
  bool colour_bar = true;                             // colour bar / legend and caption
};

// 8-bit RGB, row-major from the top-left pixel, 3 bytes per pixel.
struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;
  std::array<std::uint8_t, 3> pixel(int x, int y) const {
    const std::size_t i = 3 * (static_cast<std::size_t>(y) * width + x);
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
};

// The colour of a scaled Jacobian on the picture's map (RdYlBu, diverging): <= 0 (and degenerate)
// red (215, 48, 39), 0.25 orange, 0.5 pale yellow, 0.75 light blue, 1 blue (49, 54, 149).
std::array<std::uint8_t, 3> scaled_jacobian_colour(double scaled_jacobian);
// The outline colour of the worst hexes (magenta).
inline constexpr std::array<std::uint8_t, 3> kWorstHexColour = {255, 0, 255};

// The picture. Throws InputError if a hex references a missing node, OptionError on a bad size.
// An empty mesh gives a picture with background and caption only.
RgbImage render_mesh(const HexMesh& mesh, const RenderOptions& options);

// Where world point p lands in render_mesh(mesh, options)'s picture, in pixels (x right, y down).
std::array<double, 2> render_project(const HexMesh& mesh, const RenderOptions& options, const Vec3& p);

// The ids of the `count` worst hexes: degenerate first, then by scaled Jacobian ascending (ties: id).
std::vector<int> worst_hexes(const std::vector<double>& scaled_jacobian, int count);

// The histogram picture of a scaled-Jacobian summary (bins and counts of stats.bin_counts).
RgbImage render_histogram(const MetricStats& scaled_jacobian, int width_px = 480, int height_px = 300);

// PNG bytes of an image (stb_image_write), and an atomic write of them (IoError on failure).
std::string encode_png(const RgbImage& image);
void write_png(const std::string& path, const RgbImage& image);

}  // namespace hf
