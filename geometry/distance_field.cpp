#include "geometry/distance_field.hpp"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/MeshToVolume.h>

#include <cmath>
#include <mutex>
#include <string>

#include "src/common/errors.hpp"

namespace hf {
namespace {

// Feeds the surface to OpenVDB in index space without copying it to float.
struct IndexSpaceMesh {
  const SurfaceMesh* surface;
  double inv_voxel;
  size_t polygonCount() const { return surface->triangles.size(); }
  size_t pointCount() const { return surface->vertices.size(); }
  size_t vertexCount(size_t) const { return 3; }
  void getIndexSpacePoint(size_t n, size_t v, openvdb::Vec3d& pos) const {
    const Vec3& p = surface->vertices[surface->triangles[n][v]];
    pos = openvdb::Vec3d(p.x() * inv_voxel, p.y() * inv_voxel, p.z() * inv_voxel);
  }
};

void initialize_openvdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

}  // namespace

struct DistanceField::Impl {
  openvdb::FloatGrid::Ptr grid;
  double voxel = 0.0;
  double inv_voxel = 0.0;
  double band = 0.0;
};

DistanceField::DistanceField(const SurfaceMesh& surface, const DistanceFieldOptions& options)
    : impl_(std::make_unique<Impl>()) {
  if (!(options.voxel_size_world > 0.0) || !std::isfinite(options.voxel_size_world))
    throw OptionError("voxel_size_world", "must be a positive length, got " + std::to_string(options.voxel_size_world));
  if (!(options.band_width_world > 0.0) || !std::isfinite(options.band_width_world))
    throw OptionError("band_width_world", "must be a positive length, got " + std::to_string(options.band_width_world));
  if (surface.triangles.empty()) throw InputError(surface.source, "surface has no triangles");
  const Box3 box = bounding_box(surface);
  const double span = (box.hi.cwiseAbs().cwiseMax(box.lo.cwiseAbs())).maxCoeff() + options.band_width_world;
  if (span / options.voxel_size_world > double(1 << 30))
    throw InputError(surface.source, "surface too large for voxel size " + std::to_string(options.voxel_size_world),
                     {}, "a larger voxel (cell) size");
  initialize_openvdb();

  impl_->voxel = options.voxel_size_world;
  impl_->inv_voxel = 1.0 / options.voxel_size_world;
  impl_->band = options.band_width_world;
  // Two voxels more than asked, so all 8 voxels around any point within the band hold exact values.
  const float band_voxels = static_cast<float>(std::ceil(options.band_width_world / options.voxel_size_world) + 2.0);
  openvdb::math::Transform::Ptr xform = openvdb::math::Transform::createLinearTransform(options.voxel_size_world);
  IndexSpaceMesh mesh{&surface, impl_->inv_voxel};
  // Renormalization would smooth the values near the surface; the surface is checked closed and
  // manifold before we get here, so exact distances are better.
  impl_->grid = openvdb::tools::meshToVolume<openvdb::FloatGrid>(mesh, *xform, band_voxels, band_voxels,
                                                                 openvdb::tools::DISABLE_RENORMALIZATION);
}

DistanceField::~DistanceField() = default;
DistanceField::DistanceField(DistanceField&&) noexcept = default;
DistanceField& DistanceField::operator=(DistanceField&&) noexcept = default;

double DistanceField::signed_distance(const Vec3& p) const {
  // An unregistered accessor per call: nothing writes the tree after construction, so this is safe
  // to use from many threads and avoids the registry lock of a safe accessor.
  auto acc = impl_->grid->getConstUnsafeAccessor();
  const openvdb::Vec3R ijk(p.x() * impl_->inv_voxel, p.y() * impl_->inv_voxel, p.z() * impl_->inv_voxel);
  return static_cast<double>(openvdb::tools::BoxSampler::sample(acc, ijk));
}

double DistanceField::voxel_size_world() const { return impl_->voxel; }
double DistanceField::band_width_world() const { return impl_->band; }
double DistanceField::error_world() const { return 0.5 * std::sqrt(3.0) * impl_->voxel; }
std::size_t DistanceField::active_voxel_count() const { return impl_->grid->activeVoxelCount(); }
std::size_t DistanceField::memory_bytes() const { return impl_->grid->memUsage(); }

}  // namespace hf
