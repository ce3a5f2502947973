#include "geometry/distance_field.hpp"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Composite.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/MeshToVolume.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <mutex>
#include <numeric>
#include <string>
#include <vector>

#include "src/common/errors.hpp"
#include "src/common/text.hpp"

namespace hf {
namespace {

// Feeds triangles `which` of the surface to OpenVDB in index space without copying them to float.
// Index space is relative to `origin` (the bounding-box centre), in voxels: the same numbers for
// the same part at any scale and any distance from the world origin, so OpenVDB never sees a
// tiny voxel (its transforms refuse scales below ~1e-5) nor index coordinates beyond int32.
struct IndexSpaceMesh {
  const SurfaceMesh* surface;
  const std::vector<int>* which;
  Vec3 origin;
  double inv_voxel;
  size_t polygonCount() const { return which->size(); }
  size_t pointCount() const { return surface->vertices.size(); }
  size_t vertexCount(size_t) const { return 3; }
  void getIndexSpacePoint(size_t n, size_t v, openvdb::Vec3d& pos) const {
    const Vec3 p = (surface->vertices[surface->triangles[(*which)[n]][v]] - origin) * inv_voxel;
    pos = openvdb::Vec3d(p.x(), p.y(), p.z());
  }
};

// Shells: triangles connected through shared vertices (union-find), numbered by first triangle.
std::vector<std::vector<int>> shells_of(const SurfaceMesh& s) {
  std::vector<int> parent(s.vertices.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (const Triangle& t : s.triangles)
    for (int k = 1; k < 3; ++k) {
      int a = find(t[0]), b = find(t[k]);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  std::vector<int> shell_of_root(s.vertices.size(), -1);
  std::vector<std::vector<int>> shells;
  for (int t = 0; t < static_cast<int>(s.triangles.size()); ++t) {
    int r = find(s.triangles[t][0]);
    if (shell_of_root[r] < 0) {
      shell_of_root[r] = static_cast<int>(shells.size());
      shells.emplace_back();
    }
    shells[shell_of_root[r]].push_back(t);
  }
  return shells;
}

// Is p inside the closed shell? Ray parity in double arithmetic; a ray that passes within a tiny
// margin of an edge is replaced by the next of a few fixed skew directions. Only used to nest
// disjoint shells (p is a vertex of another shell, so far from this one in practice).
bool inside_shell(const SurfaceMesh& s, const std::vector<int>& shell, const Vec3& p) {
  static const std::array<Vec3, 4> directions = {Vec3(0.5773, 0.5774, 0.5775).normalized(),
                                                 Vec3(-0.3127, 0.8211, 0.4774).normalized(),
                                                 Vec3(0.7071, -0.1234, -0.6963).normalized(),
                                                 Vec3(-0.2311, -0.4567, 0.8590).normalized()};
  for (const Vec3& d : directions) {
    int crossings = 0;
    bool ambiguous = false;
    for (int t : shell) {
      const Vec3& a = s.vertices[s.triangles[t][0]];
      const Vec3 e1 = s.vertices[s.triangles[t][1]] - a, e2 = s.vertices[s.triangles[t][2]] - a;
      const Vec3 h = d.cross(e2);
      const double det = e1.dot(h);
      if (std::abs(det) < 1e-14 * e1.norm() * e2.norm()) continue;  // ray parallel to the triangle
      const Vec3 q = p - a;
      const double u = q.dot(h) / det;
      const Vec3 w = q.cross(e1);
      const double v = d.dot(w) / det;
      const double dist = e2.dot(w) / det;
      const double margin = 1e-9;
      if (u < -margin || v < -margin || u + v > 1 + margin || dist < 0) continue;
      if (u < margin || v < margin || u + v > 1 - margin || dist < margin) {
        ambiguous = true;
        break;
      }
      ++crossings;
    }
    if (!ambiguous) return crossings % 2 == 1;
  }
  return false;
}

openvdb::FloatGrid::Ptr level_set(const SurfaceMesh& s, const std::vector<int>& which, const Vec3& origin,
                                  double voxel, float band_voxels) {
  // Points come in index space already; the grid's own transform is the identity, and values are
  // in voxels (signed_distance scales them back to world units).
  openvdb::math::Transform::Ptr xform = openvdb::math::Transform::createLinearTransform(1.0);
  IndexSpaceMesh mesh{&s, &which, origin, 1.0 / voxel};
  // Renormalization would smooth the values near the surface; the surface is checked closed and
  // manifold before we get here, so exact distances are better.
  return openvdb::tools::meshToVolume<openvdb::FloatGrid>(mesh, *xform, band_voxels, band_voxels,
                                                          openvdb::tools::DISABLE_RENORMALIZATION);
}

void initialize_openvdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

}  // namespace

struct DistanceField::Impl {
  openvdb::FloatGrid::Ptr grid;  // distances in voxels, index space relative to origin
  Vec3 origin = Vec3::Zero();    // the surface's bounding-box centre, world units
  double voxel = 0.0;
  double inv_voxel = 0.0;
  double band = 0.0;
};

DistanceField::DistanceField(const SurfaceMesh& surface, const DistanceFieldOptions& options)
    : impl_(std::make_unique<Impl>()) {
  if (!(options.voxel_size_world > 0.0) || !std::isfinite(options.voxel_size_world))
    throw OptionError("voxel_size_world", "must be a positive length, got " + fmt(options.voxel_size_world));
  if (!(options.band_width_world > 0.0) || !std::isfinite(options.band_width_world))
    throw OptionError("band_width_world", "must be a positive length, got " + fmt(options.band_width_world));
  if (surface.triangles.empty()) throw InputError(surface.source, "surface has no triangles");
  const Box3 box = bounding_box(surface);
  impl_->origin = box.centre();
  // Index coordinates are relative to the box centre: only the part's size counts, not its place.
  const double span = 0.5 * box.size().maxCoeff() + options.band_width_world;
  if (!(span / options.voxel_size_world <= double(1 << 30)))
    throw OptionError("cell-size", "voxel size " + fmt(options.voxel_size_world) + " gives more than 2^30 "
                      "voxels along the part (" + fmt(box.size().maxCoeff()) + " long); use a larger --cell-size");
  initialize_openvdb();

  impl_->voxel = options.voxel_size_world;
  impl_->inv_voxel = 1.0 / options.voxel_size_world;
  impl_->band = options.band_width_world;
  // Two voxels more than asked, so all 8 voxels around any point within the band hold exact values.
  const float band_voxels = static_cast<float>(std::ceil(options.band_width_world / options.voxel_size_world) + 2.0);

  // OpenVDB decides the sign by flooding the outside from the grid's border, so the inside of a
  // cavity would come out negative. Shells are therefore grouped by nesting depth (how many other
  // shells hold them) and composed: depth 0 minus depth 1 (cavities), union depth 2, and so on.
  // Voxel-wise max(a, -b) / min(a, b) is exact here because the shells do not cross.
  std::vector<std::vector<int>> shells = shells_of(surface);
  std::vector<std::vector<int>> levels(1);
  if (shells.size() == 1) {
    levels[0] = std::move(shells[0]);
  } else {
    std::vector<Box3> boxes(shells.size());
    for (size_t i = 0; i < shells.size(); ++i)
      for (int t : shells[i])
        for (int v : surface.triangles[t]) boxes[i].extend(surface.vertices[v]);
    for (size_t i = 0; i < shells.size(); ++i) {
      const Vec3& p = surface.vertices[surface.triangles[shells[i][0]][0]];
      size_t depth = 0;
      for (size_t j = 0; j < shells.size(); ++j) {
        if (j == i || (p.array() < boxes[j].lo.array()).any() || (p.array() > boxes[j].hi.array()).any()) continue;
        depth += inside_shell(surface, shells[j], p);
      }
      if (levels.size() <= depth) levels.resize(depth + 1);
      levels[depth].insert(levels[depth].end(), shells[i].begin(), shells[i].end());
    }
  }
  impl_->grid = level_set(surface, levels[0], impl_->origin, options.voxel_size_world, band_voxels);
  for (size_t k = 1; k < levels.size(); ++k) {
    if (levels[k].empty()) continue;
    openvdb::FloatGrid::Ptr next = level_set(surface, levels[k], impl_->origin, options.voxel_size_world, band_voxels);
    if (k % 2 == 1)
      openvdb::tools::csgDifference(*impl_->grid, *next);
    else
      openvdb::tools::csgUnion(*impl_->grid, *next);
  }
}

DistanceField::~DistanceField() = default;
DistanceField::DistanceField(DistanceField&&) noexcept = default;
DistanceField& DistanceField::operator=(DistanceField&&) noexcept = default;

double DistanceField::signed_distance(const Vec3& p) const {
  // An unregistered accessor per call: nothing writes the tree after construction, so this is safe
  // to use from many threads and avoids the registry lock of a safe accessor.
  auto acc = impl_->grid->getConstUnsafeAccessor();
  const Vec3 q = (p - impl_->origin) * impl_->inv_voxel;
  const openvdb::Vec3R ijk(q.x(), q.y(), q.z());
  return static_cast<double>(openvdb::tools::BoxSampler::sample(acc, ijk)) * impl_->voxel;
}

double DistanceField::voxel_size_world() const { return impl_->voxel; }
double DistanceField::band_width_world() const { return impl_->band; }
double DistanceField::error_world() const { return 0.5 * std::sqrt(3.0) * impl_->voxel; }
std::size_t DistanceField::active_voxel_count() const { return impl_->grid->activeVoxelCount(); }
std::size_t DistanceField::memory_bytes() const { return impl_->grid->memUsage(); }

}  // namespace hf
