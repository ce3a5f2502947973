// Gmsh 4.1 ASCII (.msh): one surface entity and physical group per patch, one volume entity and
// physical group "volume". All nodes are listed under the volume entity; Gmsh looks nodes up by tag.
#include <ostream>

#include "src/common/errors.hpp"
#include "src/mesh_io_internal.hpp"

namespace hf::mesh_io_detail {
namespace {

constexpr int kGmshQuad4 = 3;
constexpr int kGmshHex8 = 5;

Box3 box_of(const HexMesh& mesh, const std::vector<Quad>& quads) {
  Box3 b;
  for (const Quad& q : quads)
    for (int v : q) b.extend(mesh.positions[v]);
  return b;
}

void write_box(std::ostream& out, const Box3& b) {
  const Vec3 lo = b.empty() ? Vec3::Zero() : b.lo, hi = b.empty() ? Vec3::Zero() : b.hi;
  out << format_double(lo.x()) << ' ' << format_double(lo.y()) << ' ' << format_double(lo.z()) << ' '
      << format_double(hi.x()) << ' ' << format_double(hi.y()) << ' ' << format_double(hi.z());
}

}  // namespace

void write_msh(const std::string& path, const HexMesh& mesh, const MeshWriteOptions& options) {
  const ExportSets sets = build_export_sets(mesh, options);
  const int n = mesh.node_count(), m = mesh.hex_count();
  const int surfaces = static_cast<int>(sets.patch_faces.size());
  const int volume_tag = 1;
  write_stream_atomically(path, [&](std::ostream& out) {
    out << "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n";
    // Physical tags: surface patch i -> i + 1 (dimension 2), the volume -> 1 (dimension 3).
    out << "$PhysicalNames\n" << surfaces + 1 << '\n';
    for (int i = 0; i < surfaces; ++i) out << "2 " << i + 1 << " \"" << sets.patch_faces[i].name << "\"\n";
    out << "3 " << volume_tag << " \"volume\"\n$EndPhysicalNames\n";

    out << "$Entities\n0 0 " << surfaces << " 1\n";
    for (int i = 0; i < surfaces; ++i) {
      out << i + 1 << ' ';
      write_box(out, box_of(mesh, sets.patch_faces[i].quads));
      out << " 1 " << i + 1 << " 0\n";
    }
    Box3 all;
    for (const Vec3& p : mesh.positions) all.extend(p);
    out << volume_tag << ' ';
    write_box(out, all);
    out << " 1 " << volume_tag << ' ' << surfaces;
    for (int i = 0; i < surfaces; ++i) out << ' ' << i + 1;
    out << "\n$EndEntities\n";

    out << "$Nodes\n1 " << n << ' ' << (n ? 1 : 0) << ' ' << n << '\n';
    out << "3 " << volume_tag << " 0 " << n << '\n';
    for (int v = 1; v <= n; ++v) out << v << '\n';
    for (const Vec3& p : mesh.positions)
      out << format_double(p.x()) << ' ' << format_double(p.y()) << ' ' << format_double(p.z()) << '\n';
    out << "$EndNodes\n";

    const long long quads = static_cast<long long>(sets.quads.size());
    const long long elements = quads + m;
    out << "$Elements\n" << surfaces + 1 << ' ' << elements << ' ' << (elements ? 1 : 0) << ' ' << elements << '\n';
    long long tag = 1;
    for (int i = 0; i < surfaces; ++i) {
      out << "2 " << i + 1 << ' ' << kGmshQuad4 << ' ' << sets.patch_faces[i].quads.size() << '\n';
      for (const Quad& q : sets.patch_faces[i].quads)
        out << tag++ << ' ' << q[0] + 1 << ' ' << q[1] + 1 << ' ' << q[2] + 1 << ' ' << q[3] + 1 << '\n';
    }
    out << "3 " << volume_tag << ' ' << kGmshHex8 << ' ' << m << '\n';
    for (const Hex& h : mesh.hexes) {  // Gmsh's hexahedron uses the VTK corner order
      out << tag++;
      for (int v : h) out << ' ' << v + 1;
      out << '\n';
    }
    out << "$EndElements\n";
  });
}

}  // namespace hf::mesh_io_detail
